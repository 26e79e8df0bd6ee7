//! Coefficients made ready to pack: converted coefficients of a volume with invalid
//! probes filled by dilation and a single chroma found, laid out in texture slots; the
//! packing and decoding of one such volume in one storage, and what it left out.

use super::records::LeftOut;
use super::{PackOptions, PackedTexture, Storage, TextureSlot};
use crate::budget::{dilate_invalid, single_chroma};
use crate::encoding::Encoding;
use crate::error::Result;

/// Coefficients ready to pack: converted, invalid probes filled, single chroma found.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// Encoding.
    pub encoding: Encoding,
    /// Values stored per probe (`cpp`, or `cpp/3` for a single-chroma scene).
    pub stored_cpp: usize,
    /// Stored values (probe-major).
    pub stored: Vec<f32>,
    /// The texture layout.
    pub slots: Vec<TextureSlot>,
    /// Single chroma, if found.
    pub chroma: Option<[f32; 3]>,
    /// Invalid probes filled.
    pub filled: usize,
    /// The texture layout's arrangement (per lobe, or antipodal pairs in double depth:
    /// [`super::antipodal`]); set by [`Prepared::with_layout`].
    pub layout: super::Layout,
}

/// Relative tolerance for the single-chroma test: f32 rounding of the conversion.
pub const CHROMA_TOL: f64 = 1e-6;

/// Prepares `coeffs` (encoding `enc`, probe-major) of a volume for packing.
pub fn prepare(enc: &Encoding, coeffs: &[f32], dims: [u32; 3], valid: Option<&[bool]>) -> Prepared {
    let cpp = enc.coeffs_per_probe();
    let mut c = coeffs.to_vec();
    let filled = valid.map_or(0, |v| dilate_invalid(dims, cpp, &mut c, v));
    let rgb = enc.space() == crate::encoding::ColorSpace::Rgb
        && enc.layout() == crate::encoding::Layout::Interleaved;
    let chroma = if rgb {
        single_chroma(&c, cpp, valid, CHROMA_TOL)
    } else {
        None
    };
    match chroma {
        Some(ch) => {
            let n = cpp / 3;
            Prepared {
                encoding: enc.clone(),
                stored_cpp: n,
                stored: mono_values(&c, ch),
                slots: mono_slots(n),
                chroma,
                filled,
                layout: super::Layout::PerLobe,
            }
        }
        None => Prepared {
            encoding: enc.clone(),
            stored_cpp: cpp,
            stored: c,
            slots: super::layout(enc),
            chroma: None,
            filled,
            layout: super::Layout::PerLobe,
        },
    }
}

/// The stored values of a single-chroma scene: each (r, g, b) triple of `c` projected
/// on `chroma` (`cpp/3` values per probe).
pub(crate) fn mono_values(c: &[f32], ch: [f32; 3]) -> Vec<f32> {
    let n2: f32 = ch.iter().map(|x| x * x).sum();
    c.chunks_exact(3)
        .map(|t| (t[0] * ch[0] + t[1] * ch[1] + t[2] * ch[2]) / n2)
        .collect()
}

/// The texture slots of a single-chroma scene with `n` stored values per probe.
pub(crate) fn mono_slots(n: usize) -> Vec<TextureSlot> {
    (0..n.div_ceil(3))
        .map(|j| {
            let ch = [0, 1, 2].map(|k| (3 * j + k < n).then_some(3 * j + k));
            TextureSlot {
                name: format!("m{j:02}"),
                channels: ch,
                meaning: ch.map(|x| x.map_or("unused".into(), |k| format!("c{k}"))),
            }
        })
        .collect()
}

/// The leave-out record of a per-volume pack of `encoding` in `storage` into `slots`
/// texture slots, of `textures` packed textures `written` written (the others constant).
#[allow(clippy::too_many_arguments)]
pub(crate) fn left_out_record(
    encoding: &Encoding,
    filled: usize,
    chroma: Option<[f32; 3]>,
    slots: usize,
    textures: usize,
    written: usize,
    storage: Storage,
    per_texture: usize,
) -> LeftOut {
    let full = super::layout(encoding).len();
    LeftOut {
        invalid_probes_filled: filled,
        single_chroma: chroma,
        textures_saved_by_chroma: full - slots,
        constant_textures: (textures - written) / per_texture,
        constant_bricks: 0,
        full_bytes_per_probe: storage.bytes_per_probe(full),
        bytes_per_probe: storage.bytes_per_probe(written),
    }
}

impl Prepared {
    /// The same volume in `layout`: an error naming why when the antipodal layout does
    /// not apply (an encoding without antipodal lobes, or a single-chroma scene, whose
    /// scalar textures hold three lobes each).
    pub fn with_layout(mut self, layout: super::Layout) -> Result<Prepared> {
        if layout == super::Layout::Antipodal {
            if self.chroma.is_some() {
                return Err(crate::error::Error::Unsupported(format!(
                    "the antipodal layout has no single-chroma form: this scene has one chroma, stored as {} scalar textures; pack it per lobe",
                    self.slots.len()
                )));
            }
            super::antipodal::pairs(&self.encoding)?;
        }
        self.layout = layout;
        Ok(self)
    }

    /// Packs with `opts`.
    pub fn pack(
        &self,
        dims: [u32; 3],
        opts: &PackOptions,
    ) -> Result<(Vec<PackedTexture>, super::PackStats)> {
        match self.layout {
            super::Layout::PerLobe => {
                super::pack_slots(dims, &self.slots, self.stored_cpp, &self.stored, opts)
            }
            super::Layout::Antipodal => super::antipodal::pack(
                dims,
                &self.encoding,
                &self.slots,
                self.stored_cpp,
                &self.stored,
                opts,
            ),
        }
    }

    /// Decodes packed textures back to full coefficients (`encoding.coeffs_per_probe()`).
    pub fn decode(&self, textures: &[PackedTexture], probes: usize) -> Result<Vec<f32>> {
        let dec = textures
            .iter()
            .map(|t| Ok((t.slot.clone(), t.decode(probes)?)))
            .collect::<Result<Vec<_>>>()?;
        let v = super::unpack(probes, self.stored_cpp, &dec)?;
        Ok(match self.chroma {
            Some(ch) => v
                .iter()
                .flat_map(|&s| [s * ch[0], s * ch[1], s * ch[2]])
                .collect(),
            None => v,
        })
    }

    /// The leave-out record for `textures` written in `storage`.
    pub fn left_out(&self, textures: &[PackedTexture], storage: Storage) -> LeftOut {
        let written = textures.iter().filter(|t| t.texture.is_some()).count();
        // Antipodal pairs are one texture each (of twice the depth).
        let per = if self.layout == super::Layout::Antipodal {
            2
        } else {
            1
        };
        left_out_record(
            &self.encoding,
            self.filled,
            self.chroma,
            self.slots.len(),
            textures.len(),
            written,
            storage,
            per,
        )
    }
}
