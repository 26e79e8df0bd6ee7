//! A packed volume on a real GPU API through the library's device layer
//! (`probepack::gpu`), with the decoded raw texels the CPU emulation of `tests/gpu.rs`
//! filters.

#![allow(dead_code)]

pub use probepack::gpu::{Batch, Gpu};
use probepack::pack::manifest::Manifest;
use probepack::shader::{self, ShaderSpec};
use std::path::Path;

/// The first adapter with the features packed volumes need, or why there is none.
pub fn gpu() -> Result<Gpu, String> {
    Gpu::new().map_err(|e| e.to_string())
}

fn decode(dir: &Path, file: &str) -> Vec<[f32; 3]> {
    let tex = probepack::container::read_texture(&dir.join(file)).unwrap();
    probepack::pack::decode_texture(
        &tex,
        &probepack::bc1::RangeMap::identity(probepack::bc1::Transfer::Linear),
    )
    .unwrap()
}

/// A per-volume pack bound for its shader.
pub struct Bound {
    pub spec: ShaderSpec,
    pub manifest: Manifest,
    pub bound: probepack::gpu::Bound,
    /// The decoded raw texels (before the value map) of each texture, `None` for a
    /// constant one: what the CPU emulation filters.
    pub raw: Vec<Option<Vec<[f32; 3]>>>,
}

/// Loads the packed volume of `manifest_path` onto `gpu` (the shipped text must be
/// what naga validates).
pub fn bind(gpu: &Gpu, manifest_path: &Path) -> Bound {
    let (bound, spec, m) = gpu.bind_manifest(manifest_path).unwrap();
    spec.source(shader::Lang::Wgsl).unwrap();
    let dir = manifest_path.parent().unwrap();
    let raw = m
        .textures
        .iter()
        .map(|t| t.file.as_ref().map(|f| decode(dir, f)))
        .collect();
    Bound {
        spec,
        manifest: m,
        bound,
        raw,
    }
}

/// A per-brick pack bound for its shader.
pub struct BrickBound {
    pub spec: shader::BrickShaderSpec,
    pub manifest: Manifest,
    pub bound: probepack::gpu::Bound,
    /// Per group, the decoded raw texels (before the value map) of each atlas texture.
    pub raw: Vec<Vec<Vec<[f32; 3]>>>,
}

/// Loads the per-brick volume of `manifest_path` onto `gpu`.
pub fn bind_bricks(gpu: &Gpu, manifest_path: &Path) -> BrickBound {
    let (bound, spec, m) = gpu.bind_bricks(manifest_path).unwrap();
    assert_eq!(m.shader.as_deref(), Some(spec.entry().as_str()));
    spec.source(shader::Lang::Wgsl).unwrap();
    let dir = manifest_path.parent().unwrap();
    let raw = m
        .bricks
        .as_ref()
        .unwrap()
        .groups
        .iter()
        .map(|g| {
            g.textures
                .iter()
                .map(|t| decode(dir, t.file.as_ref().unwrap()))
                .collect()
        })
        .collect();
    BrickBound {
        spec,
        manifest: m,
        bound,
        raw,
    }
}

/// A bound volume of either kind.
pub trait Pipelined {
    fn bound(&self) -> &probepack::gpu::Bound;
}
impl Pipelined for Bound {
    fn bound(&self) -> &probepack::gpu::Bound {
        &self.bound
    }
}
impl Pipelined for BrickBound {
    fn bound(&self) -> &probepack::gpu::Bound {
        &self.bound
    }
}

/// Prepares `queries` (position, normal) for `b`.
pub fn batch(gpu: &Gpu, b: &impl Pipelined, queries: &[([f32; 3], [f32; 3])]) -> Batch {
    gpu.batch(b.bound(), queries).unwrap()
}

/// Runs the batch and reads the results back.
pub fn run(gpu: &Gpu, b: &impl Pipelined, batch: &Batch) -> Vec<[f32; 3]> {
    gpu.run(b.bound(), batch).unwrap()
}
