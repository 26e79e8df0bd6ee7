//! The GPU side of `report`: each candidate's GPU cost ([`crate::gpu::cost`]) and,
//! when asked for, its preview images ([`crate::gpu::preview`]) against the input
//! volume in its own encoding, stored exactly (RGBA32F) and read by its own shader.

use super::Input;
use crate::encoding::Encoding;
use crate::gpu::cost::{GpuCost, Meter};
use crate::gpu::preview::Preview;
use crate::pack::pipeline::Prepared;
use crate::pack::{PackedTexture, Storage};

/// The meter, the previews rendered so far and why none could be.
pub(super) struct GpuSide {
    meter: Meter,
    /// Previews asked for and possible so far.
    preview: bool,
    preview_na: Option<String>,
    previews: Vec<(String, Preview)>,
    #[cfg(feature = "gpu")]
    reference: Option<crate::gpu::Bound>,
}

impl GpuSide {
    pub(super) fn new(lookups: usize, software: bool, preview: bool, input: &Input) -> GpuSide {
        // Previews need a device even when nothing is timed.
        let meter = Meter::new(lookups, preview, software);
        let mut side = GpuSide {
            meter,
            preview,
            preview_na: None,
            previews: Vec::new(),
            #[cfg(feature = "gpu")]
            reference: None,
        };
        if preview {
            if let Input::EnvMap(_) = input {
                side.no_preview("an environment map has no volume to slice".into());
            }
            #[cfg(not(feature = "gpu"))]
            side.no_preview(side.meter.adapter());
        }
        side
    }

    fn no_preview(&mut self, why: String) {
        self.preview = false;
        self.preview_na = Some(why);
    }

    /// Binds the reference of the previews: `coeffs` (the input in `encoding`, probe
    /// major) of a volume of `dims`, stored exactly.
    pub(super) fn reference(
        &mut self,
        encoding: &Encoding,
        coeffs: &[f32],
        dims: [u32; 3],
        valid: Option<&[bool]>,
    ) {
        if !self.preview {
            return;
        }
        #[cfg(feature = "gpu")]
        {
            let prep = crate::pack::pipeline::prepare(encoding, coeffs, dims, valid);
            let o = crate::pack::PackOptions {
                storage: Storage::Rgba32f,
                ..Default::default()
            };
            match prep
                .pack(dims, &o)
                .and_then(|(tex, _)| self.meter.bind(&prep, Storage::Rgba32f, dims, &tex))
            {
                Ok(b) => self.reference = Some(b),
                Err(e) => self.no_preview(format!("reference {}: {e}", encoding.name())),
            }
        }
        #[cfg(not(feature = "gpu"))]
        let _ = (encoding, coeffs, dims, valid);
    }

    /// The GPU cost of the candidate `name` (`prep` packed as `textures` in
    /// `storage`), and its preview when asked for.
    pub(super) fn candidate(
        &mut self,
        name: &str,
        prep: &Prepared,
        storage: Storage,
        dims: [u32; 3],
        textures: &[PackedTexture],
    ) -> GpuCost {
        let cost = self.meter.measure(prep, storage, dims, textures);
        #[cfg(not(feature = "gpu"))]
        let _ = name;
        if self.preview {
            #[cfg(feature = "gpu")]
            {
                let r = (|| {
                    let gpu = self
                        .meter
                        .gpu()
                        .ok_or_else(|| crate::Error::Unsupported(self.meter.adapter()))?;
                    let reference = self
                        .reference
                        .as_ref()
                        .ok_or_else(|| crate::Error::Unsupported("no reference".into()))?;
                    let b = self.meter.bind(prep, storage, dims, textures)?;
                    crate::gpu::preview::render(gpu, reference, &b, dims)
                })();
                match r {
                    Ok(p) => self.previews.push((name.to_string(), p)),
                    Err(e) => self.no_preview(format!("{name}: {e}")),
                }
            }
        }
        cost
    }

    /// The adapter, why previews are missing, and the previews.
    pub(super) fn finish(self) -> (String, Option<String>, Vec<(String, Preview)>) {
        (self.meter.adapter(), self.preview_na, self.previews)
    }
}
