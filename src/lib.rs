//! probepack: convert light-probe encodings by exact least-squares cross-projection,
//! pack them into GPU textures, and measure the error every step introduces.
//!
//! The types a tool needs are at the top level; each command of the `probepack`
//! binary is one call:
//!
//! - read and write probe data: [`read`], [`write`] ([`FormatKind`], [`ReadOptions`],
//!   [`WriteOptions`]), giving a [`ProbeData`] (a [`ProbeSet`] or a [`ProbeVolume`]
//!   with its [`Convention`]);
//! - convert between encodings: [`Converter`] on coefficients, [`convert_file`] on
//!   files ([`ConvertOptions`]); evaluate a probe with a [`Lookup`];
//! - pack into GPU textures and record the error: [`pack_file`] / [`pack_file_with`]
//!   ([`PackFileOptions`], [`Storage`], [`Profile`], [`ContainerKind`], [`Budget`]),
//!   writing a [`Manifest`]; check it with [`validate::validate`];
//! - compare candidates: [`report::run`] ([`ReportOptions`]);
//! - the lookup shaders of packed layouts: [`shader`]; run on a GPU API (feature `gpu`):
//!   [`gpu`].
//!
//! Long runs report [`Progress`] to a callback; the library never prints. Errors are
//! one typed [`Error`] that names the file, the position and what was expected.
//!
//! Cargo features: `cli` (default) builds the `probepack` binary and pulls in its own
//! crates (clap, indicatif, anyhow, ctrlc); a tool that embeds the library depends on
//! it with `default-features = false`.
//!
//! Modules hidden from these docs (`ico`, `quadrature`, `linalg`, `projection`,
//! `envproj`, `table`, `names`, `fsio`, `stream`, `stability`, `isa`, `bc1`, `bc6h`) are the
//! numerical and file machinery behind the API above. They stay public for the
//! crate's own binary, tests and benchmarks, and are not part of the supported API.

#![warn(missing_docs)]

pub mod basis;
pub mod batch;
#[doc(hidden)]
pub mod bc1;
#[doc(hidden)]
pub mod bc6h;
pub mod budget;
pub mod codec;
pub mod container;
pub mod convert;
pub mod encoding;
pub mod envmap;
#[doc(hidden)]
pub mod envproj;
pub mod error;
#[doc(hidden)]
pub mod fsio;
pub mod gpu;
#[doc(hidden)]
pub mod ico;
pub mod io;
#[doc(hidden)]
pub mod isa;
#[doc(hidden)]
pub mod linalg;
pub mod lookup;
pub mod metrics;
#[doc(hidden)]
pub mod names;
pub mod pack;
pub mod probe;
pub mod progress;
#[doc(hidden)]
pub mod projection;
#[doc(hidden)]
pub mod quadrature;
pub mod report;
pub mod sh;
pub mod shader;
pub mod signal;
#[doc(hidden)]
pub mod stability;
#[doc(hidden)]
pub mod stream;
#[doc(hidden)]
pub mod stream_summary;
#[doc(hidden)]
pub mod table;
#[cfg(test)]
mod testutil;
pub mod texture;
pub mod validate;
#[doc(hidden)]
pub mod validate_stream;

pub use basis::Basis;
pub use budget::Budget;
pub use codec::{Codec, PackOptions, Profile, Storage, Transfer};
pub use container::ContainerKind;
pub use convert::{convert_file, ConvertOptions, ConvertReport, Dering};
pub use encoding::{Converter, Encoding};
pub use error::{Error, NonFinitePolicy, Result};
pub use fsio::remove_temporaries;
pub use io::{read, write, FormatKind, Loaded, ProbeData, ReadOptions, WriteOptions};
pub use lookup::Lookup;
pub use metrics::{DirectionSet, Metric, ProbeError, Summary};
pub use pack::manifest::Manifest;
pub use pack::pipeline::{pack_file, pack_file_with, PackFileOptions};
pub use probe::{Convention, ProbeSet, ProbeVolume};
pub use progress::Progress;
pub use report::ReportOptions;
pub use signal::StoredSignal;
pub use texture::{Texture, TextureFormat};
pub use validate::{Thresholds, Verdict};
