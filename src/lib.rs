//! probepack: convert light-probe encodings by exact least-squares cross-projection,
//! pack them into GPU textures, and measure the error every step introduces.
//!
//! Module map (one module per basis family and per codec, as in image-rs):
//! - [`sh`], [`ico`]: spherical harmonics and icosahedron geometry;
//! - [`basis`]: every scalar basis (SH, Ambient Cube, SG, Ambient Dice);
//! - [`quadrature`], [`linalg`], [`projection`]: exact integration and solves;
//! - [`encoding`]: RGB and YCoCg encodings built on the bases;
//! - [`table`]: the SH-reproduction metric;
//! - [`codec`]: the texture codecs behind one seam ([`codec::Codec`]), with the
//!   encoders [`bc6h`] and [`bc1`]; [`container`]: texture files;
//! - [`envmap`], [`probe`], [`io`]: data in and out;
//! - [`shader`]: the lookup shaders of packed volumes (WGSL, translated by naga).

pub mod basis;
pub mod batch;
pub mod bc1;
pub mod bc6h;
pub mod budget;
pub mod codec;
pub mod container;
pub mod convert;
pub mod encoding;
pub mod envmap;
pub mod envproj;
pub mod error;
pub mod fsio;
pub mod ico;
pub mod io;
pub mod linalg;
pub mod lookup;
pub mod metrics;
pub mod names;
pub mod pack;
pub mod probe;
pub mod projection;
pub mod quadrature;
pub mod report;
pub mod sh;
pub mod shader;
pub mod signal;
pub mod stability;
pub mod stream;
pub mod table;
pub mod texture;
pub mod validate;

pub use error::{Error, Result};
