//! The signal an output stores (`--signal`): radiance, irradiance, or irradiance / π.
//!
//! An SH lookup can apply the clamped-cosine convolution in its coefficients
//! (`E_lm = Â_l L_lm`, Funk–Hecke), so SH may store either signal. The Ambient Dice
//! family, the Ambient Cube and SG are evaluated as stored, with no convolution, so a
//! shader that uses them for diffuse lighting needs the irradiance itself stored.
//!
//! Rules (`formats/signal.md`):
//! - default: irradiance when the input is radiance and a target is evaluated without a
//!   convolution (every non-SH encoding); otherwise the input's own signal;
//! - SH input changes signal exactly, band by band (`Â_l`, [`crate::sh::irradiance_factor`]),
//!   before the cross-projection; no sampling. Irradiance → radiance divides by `Â_l` and
//!   is refused where a band with `Â_l = 0` (odd `l ≥ 3`) holds data;
//! - other input can change only the scale (irradiance ↔ irradiance / π), never the signal;
//! - errors are then measured on the stored signal: the input, in that signal, is the
//!   reference.

use crate::encoding::Encoding;
use crate::error::{Error, Result};
use crate::io::ProbeData;
use crate::probe::{sh_order, BasisScale, Convention, Frame, Signal};
use crate::sh;

/// What `--signal` accepts, for error messages and `--help`.
pub const CHOICES: &str = "radiance, irradiance or irradiance-over-pi";

/// The location of `--signal` errors.
const ARG: &str = "<argument --signal>";

/// A signal an output may store.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StoredSignal {
    /// Radiance `L`, scale 1.
    Radiance,
    /// Irradiance `E(n) = ∫ L(ω) max(0, n·ω) dω`, scale 1.
    Irradiance,
    /// `E / π` (what Unity, Filament and Source store; a white Lambertian's exit radiance).
    IrradianceOverPi,
}

impl StoredSignal {
    /// Every choice, in the order of [`CHOICES`].
    pub const ALL: [StoredSignal; 3] = [
        StoredSignal::Radiance,
        StoredSignal::Irradiance,
        StoredSignal::IrradianceOverPi,
    ];

    /// `radiance`, `irradiance` or `irradiance-over-pi`; else an error naming `--signal`
    /// and the choices.
    pub fn from_name(s: &str) -> Result<StoredSignal> {
        StoredSignal::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| Error::input(ARG, "", CHOICES, format!("'{s}'")))
    }

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            StoredSignal::Radiance => "radiance",
            StoredSignal::Irradiance => "irradiance",
            StoredSignal::IrradianceOverPi => "irradiance-over-pi",
        }
    }

    /// The convention's signal.
    pub fn signal(self) -> Signal {
        match self {
            StoredSignal::Radiance => Signal::Radiance,
            _ => Signal::Irradiance,
        }
    }

    /// The convention's scale (stored = scale × signal).
    pub fn scale(self) -> f64 {
        match self {
            StoredSignal::IrradianceOverPi => 1.0 / std::f64::consts::PI,
            _ => 1.0,
        }
    }

    /// The choice a convention stores, if its scale is one of the choices'.
    pub fn of(c: &Convention) -> Option<StoredSignal> {
        StoredSignal::ALL
            .into_iter()
            .find(|s| s.signal() == c.signal && s.scale() == c.scale)
    }

    /// `c` with this signal and scale.
    pub fn on(self, c: &Convention) -> Convention {
        Convention {
            signal: self.signal(),
            scale: self.scale(),
            ..*c
        }
    }
}

/// `radiance`, `irradiance-over-pi`, ... or, for another scale, `irradiance ×0.5`.
pub fn describe(c: &Convention) -> String {
    match StoredSignal::of(c) {
        Some(s) => s.name().to_string(),
        None => format!(
            "{} ×{}",
            match c.signal {
                Signal::Radiance => "radiance",
                Signal::Irradiance => "irradiance",
            },
            c.scale
        ),
    }
}

/// Whether `enc`'s lookup applies no convolution (every encoding but SH): a diffuse
/// shader then needs the irradiance stored.
pub fn evaluated_without_convolution(enc: &Encoding) -> bool {
    sh_order(enc.name()).is_none()
}

/// The default stored signal for `input` (the input's convention) and the `targets` an
/// output may be stored in (one for `convert`, the candidates of a budget search):
/// irradiance when the input is radiance and a target is evaluated without a
/// convolution, else the input's own signal (scale 1 unless the input's scale is
/// `1/π` on irradiance).
pub fn default_signal<'a>(
    input: &Convention,
    targets: impl IntoIterator<Item = &'a Encoding>,
) -> StoredSignal {
    let flat = targets.into_iter().any(evaluated_without_convolution);
    match input.signal {
        Signal::Radiance if flat => StoredSignal::Irradiance,
        Signal::Radiance => StoredSignal::Radiance,
        Signal::Irradiance => match StoredSignal::of(input) {
            Some(s) => s,
            None => StoredSignal::Irradiance,
        },
    }
}

/// `data` (in the form [`crate::convert::canonical`] gives) re-expressed to store `s`.
///
/// SH: exact (`Â_l` per band and the scale). Other encodings: the scale only; a change
/// of signal is an error. Irradiance SH → radiance is an error naming the first probe
/// and coefficient of a band with `Â_l = 0` that holds a non-zero value. Errors name
/// `--signal` and what the input can give.
pub fn to_signal(data: ProbeData, s: StoredSignal) -> Result<ProbeData> {
    let set = data.set();
    let from = set.convention;
    if from.signal == s.signal() && from.scale == s.scale() {
        return Ok(data);
    }
    let Some(order) = set.sh_order() else {
        if from.signal != s.signal() {
            let can = StoredSignal::ALL
                .into_iter()
                .filter(|c| c.signal() == from.signal)
                .map(|c| c.name())
                .collect::<Vec<_>>()
                .join(" or ");
            return Err(Error::input(
                ARG,
                "",
                format!(
                    "{can} (the input stores {} in {}, and only SH input changes signal \
                     exactly, by Â_l per band; choices: {CHOICES})",
                    describe(&from),
                    set.encoding.name()
                ),
                s.name(),
            ));
        }
        let f = (s.scale() / from.scale) as f32;
        let mut data = data;
        let set = match &mut data {
            ProbeData::Set(x) => x,
            ProbeData::Volume(v) => &mut v.set,
        };
        set.coeffs.iter_mut().for_each(|v| *v *= f);
        set.convention = s.on(&set.convention);
        return Ok(data);
    };
    if from.signal == Signal::Irradiance && s.signal() == Signal::Radiance {
        refuse_null_bands(
            &set.coeffs,
            set.coeffs_per_probe,
            order,
            set.encoding.name(),
        )?;
    }
    let to = Convention {
        signal: s.signal(),
        scale: s.scale(),
        cs_phase: true,
        frame: Frame::Y_UP_RIGHT,
        basis: BasisScale::Orthonormal,
    };
    Ok(match data {
        ProbeData::Set(x) => ProbeData::Set(x.convert(&to)?),
        ProbeData::Volume(v) => ProbeData::Volume(v.convert(&to)?),
    })
}

/// An error for the first non-zero value of irradiance SH `coeffs` in a band with
/// `Â_l = 0`: radiance cannot be recovered there.
fn refuse_null_bands(coeffs: &[f32], cpp: usize, order: usize, encoding: &str) -> Result<()> {
    let n = sh::len(order);
    let channels = cpp / n.max(1);
    for (p, probe) in coeffs.chunks_exact(cpp).enumerate() {
        for k in 0..n {
            let l = sh::band_of(k).0;
            if sh::irradiance_factor(l) != 0.0 {
                continue;
            }
            for c in 0..channels {
                let v = probe[k * channels + c];
                if v != 0.0 {
                    return Err(Error::input(
                        ARG,
                        format!("probe {p}, coefficient {}", k * channels + c),
                        format!(
                            "irradiance or irradiance-over-pi: the input is irradiance {encoding}, \
                             and band {l} (Â_{l} = 0) holds data, so its radiance cannot be \
                             recovered (choices: {CHOICES})"
                        ),
                        format!("radiance ({v} in band {l})"),
                    ));
                }
            }
        }
    }
    Ok(())
}
