//! The GPU cost of a candidate's lookup, as `report` records it: the time of a
//! compute pass of many `probe_lookup` calls on the adapter at hand (the shipped
//! shader over the candidate's packed textures, the harness of
//! `examples/gpu_lookup_time.rs`), and the shader's static counts from naga's IR.

use crate::bc1::Transfer;
use crate::pack::pipeline::Prepared;
use crate::pack::{PackedTexture, Storage};
use crate::shader::{ShaderSpec, TextureValues, VolumePlacement};
use serde::Serialize;

/// Rounds of the timed pass; the best round is recorded (the least disturbed by
/// other work on the machine).
pub const GPU_ROUNDS: usize = 3;
/// Seed of the timing queries (the same positions and normals for every candidate).
pub const GPU_QUERY_SEED: u64 = 0x2545_F491_4F6C_DD1D;

/// GPU cost of one candidate (`null` fields with the reason in `na` when not measured).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct GpuCost {
    /// ns per lookup: the best of [`GPU_ROUNDS`] compute passes of `lookups` lookups
    /// at random positions and normals, on the report's adapter.
    pub ns: Option<f64>,
    /// Lookups per timed pass.
    pub lookups: usize,
    /// Why `ns` is missing (no adapter, built without the `gpu` feature, an engine
    /// layout without a shipped shader, 0 lookups asked for).
    pub na: Option<String>,
    /// Texture sample expressions of `probe_lookup` (naga IR).
    pub texture_fetches: Option<usize>,
    /// Arithmetic, comparison, select, built-in and conversion expressions of
    /// `probe_lookup` and its callees, once per call site (naga IR).
    pub alu_ops: Option<usize>,
}

impl GpuCost {
    /// Not measured, and why (no static counts either: no shader).
    pub fn na(why: impl Into<String>) -> GpuCost {
        GpuCost {
            na: Some(why.into()),
            ..Default::default()
        }
    }

    /// The table cell: ns per lookup, or `n/a`.
    pub fn cell(&self) -> String {
        self.ns.map_or("n/a".into(), |v| format!("{v:.1}"))
    }
}

/// What `report` times candidates with: an adapter (or why there is none) and the
/// pass size.
pub struct Meter {
    #[cfg(feature = "gpu")]
    gpu: std::result::Result<super::Gpu, String>,
    lookups: usize,
    /// Why nothing is timed although lookups were asked for (a software adapter
    /// without `software`).
    untimed: Option<String>,
}

/// Where a packed candidate is placed for timing and previews: probe (0, 0, 0) at the
/// origin, unit spacing.
pub fn unit_placement(dims: [u32; 3]) -> VolumePlacement {
    VolumePlacement {
        origin: [0.0; 3],
        spacing: [1.0; 3],
        dims,
    }
}

/// The shader of a prepared candidate packed as `textures` in `storage`.
pub fn candidate_spec(
    prep: &Prepared,
    storage: Storage,
    textures: &[PackedTexture],
) -> crate::Result<ShaderSpec> {
    let transfer = textures
        .iter()
        .find(|t| t.texture.is_some())
        .map_or(Transfer::Linear, |t| t.map.transfer);
    ShaderSpec::new(
        prep.encoding.name(),
        storage,
        transfer,
        prep.chroma.is_some(),
    )?
    .with_layout(prep.layout)
}

/// The textures a candidate binds: `textures` as packed, or (antipodal layout) the
/// pairs merged into their double-depth textures.
pub fn bound_textures(
    prep: &Prepared,
    textures: &[PackedTexture],
) -> crate::Result<Vec<PackedTexture>> {
    match prep.layout {
        crate::pack::Layout::PerLobe => Ok(textures.to_vec()),
        crate::pack::Layout::Antipodal => {
            Ok(crate::pack::antipodal::physical(&prep.encoding, textures)?
                .into_iter()
                .map(|p| p.packed)
                .collect())
        }
    }
}

/// The `ProbeVolume` uniform block of a candidate at [`unit_placement`] (`textures`
/// as bound: [`bound_textures`]).
pub fn candidate_uniform(
    prep: &Prepared,
    storage: Storage,
    dims: [u32; 3],
    textures: &[PackedTexture],
) -> Vec<f32> {
    let maps: Vec<TextureValues> = textures
        .iter()
        .map(|t| match (&t.texture, t.constant) {
            (None, Some(c)) => TextureValues::Constant(c),
            _ => TextureValues::Mapped {
                scale: t.map.scale,
                bias: t.map.bias,
            },
        })
        .collect();
    crate::shader::uniform_block(&unit_placement(dims), storage, prep.chroma, &maps)
}

impl Meter {
    /// A meter timing passes of `lookups` lookups (0: nothing is timed) on the first
    /// usable adapter, opened when `lookups` > 0 or `device` (for previews); without
    /// one, every cost says why. On a software adapter (lavapipe: a pass costs CPU
    /// time, seconds per report) passes are timed only with `software`.
    pub fn new(lookups: usize, device: bool, software: bool) -> Meter {
        #[cfg(not(feature = "gpu"))]
        let _ = (device, software);
        #[cfg(feature = "gpu")]
        let gpu = if lookups == 0 && !device {
            Err("not timed (0 GPU lookups asked for)".into())
        } else {
            super::Gpu::new().map_err(|e| e.to_string())
        };
        #[cfg(feature = "gpu")]
        let untimed = match &gpu {
            Ok(g) if lookups > 0 && g.is_software() && !software => Some(format!(
                "not timed on the software adapter {} by default (pass --gpu-lookups N)",
                g.name()
            )),
            _ => None,
        };
        #[cfg(not(feature = "gpu"))]
        let untimed = None;
        Meter {
            #[cfg(feature = "gpu")]
            gpu,
            lookups,
            untimed,
        }
    }

    /// The adapter's name, or `n/a: ` and why there is none.
    pub fn adapter(&self) -> String {
        #[cfg(feature = "gpu")]
        {
            match &self.gpu {
                Ok(g) => g.name().to_string(),
                Err(e) => format!("n/a: {e}"),
            }
        }
        #[cfg(not(feature = "gpu"))]
        {
            format!("n/a: {}", NO_FEATURE)
        }
    }

    /// The device, when there is one.
    #[cfg(feature = "gpu")]
    pub fn gpu(&self) -> Option<&super::Gpu> {
        self.gpu.as_ref().ok()
    }

    /// Binds a candidate (`prep` packed as `textures` in `storage`) at
    /// [`unit_placement`] for its shader.
    #[cfg(feature = "gpu")]
    pub fn bind(
        &self,
        prep: &Prepared,
        storage: Storage,
        dims: [u32; 3],
        textures: &[PackedTexture],
    ) -> crate::Result<super::Bound> {
        let gpu = self
            .gpu
            .as_ref()
            .map_err(|e| crate::Error::Unsupported(e.clone()))?;
        let spec = candidate_spec(prep, storage, textures)?;
        let textures = bound_textures(prep, textures)?;
        let uniform = candidate_uniform(prep, storage, dims, &textures);
        let refs: Vec<_> = textures.iter().map(|t| t.texture.as_ref()).collect();
        gpu.bind_volume(&spec, storage, dims, &uniform, &refs)
    }

    /// The GPU cost of a candidate: the static counts of its shader (always, when it
    /// has one) and the time of its pass (when there is an adapter).
    pub fn measure(
        &self,
        prep: &Prepared,
        storage: Storage,
        dims: [u32; 3],
        textures: &[PackedTexture],
    ) -> GpuCost {
        let spec = match candidate_spec(prep, storage, textures) {
            Ok(s) => s,
            Err(e) => return GpuCost::na(format!("no shader: {e}")),
        };
        let mut cost = GpuCost {
            lookups: self.lookups,
            ..Default::default()
        };
        match spec.static_counts() {
            Ok(c) => {
                cost.texture_fetches = Some(c.texture_fetches);
                cost.alu_ops = Some(c.alu_ops);
            }
            Err(e) => cost.na = Some(e.to_string()),
        }
        if self.lookups == 0 {
            cost.na = Some("not timed (0 GPU lookups asked for)".into());
            return cost;
        }
        if let Some(why) = &self.untimed {
            cost.na = Some(why.clone());
            return cost;
        }
        match self.time(prep, storage, dims, textures) {
            Ok(ns) => cost.ns = Some(ns),
            Err(e) => cost.na = Some(e),
        }
        cost
    }

    #[cfg(feature = "gpu")]
    fn time(
        &self,
        prep: &Prepared,
        storage: Storage,
        dims: [u32; 3],
        textures: &[PackedTexture],
    ) -> std::result::Result<f64, String> {
        let gpu = self.gpu.as_ref().map_err(Clone::clone)?;
        let run = || -> crate::Result<f64> {
            let b = self.bind(prep, storage, dims, textures)?;
            let q = super::random_queries(&unit_placement(dims), self.lookups, GPU_QUERY_SEED);
            let batch = gpu.batch(&b, &q)?;
            let t = gpu.time_passes(&[(&b, &batch)], GPU_ROUNDS)?;
            Ok(super::best_and_median(&t[0]).0 * 1e9 / self.lookups as f64)
        };
        run().map_err(|e| e.to_string())
    }

    #[cfg(not(feature = "gpu"))]
    fn time(
        &self,
        _: &Prepared,
        _: Storage,
        _: [u32; 3],
        _: &[PackedTexture],
    ) -> std::result::Result<f64, String> {
        let _ = self.lookups;
        Err(NO_FEATURE.into())
    }
}

#[cfg(not(feature = "gpu"))]
const NO_FEATURE: &str = "built without the gpu feature";
