//! Streaming conversion of `PPVOL` volumes: bounded memory whatever the volume's size.
//!
//! A `PPVOL` file is a header, the validity mask and a probe-major payload (then optional
//! positions), so a conversion that treats every probe on its own (a change of basis, a
//! change of scale, CS phase or pre-scaling) can read, convert and write the payload a
//! run of probes at a time. [`convert_ppvol`] does that with the very per-probe code the
//! in-memory path runs ([`crate::convert::convert_data`]), so the bytes are the same (tested
//! against [`crate::convert::convert_file`] on volumes of several runs, for one and two
//! threads).
//!
//! What cannot stream, and falls back to the in-memory path (see [`streamable`]): a
//! change of frame of SH input (it permutes the grid, so an output probe comes from
//! another position in the file), `--dering` and `--nonnegative` (their reports are
//! volume-wide statistics), irradiance input unless the output keeps irradiance (going
//! back to radiance is refused at the first probe that cannot, named by its index in the
//! file), and every other file format (they are text, or compressed, or written by a
//! crate that takes whole images).
//!
//! Memory: two runs of at most [`RUN_BYTES`] of input each (one being read while the
//! other converts), their f32 copies and outputs, and the validity mask (`n/8` bytes:
//! 12.5 MB for 10⁸ probes).

use crate::convert::{ConvertOptions, ConvertReport};
use crate::encoding::Encoding;
use crate::error::{Error, Location, Result};
use crate::io::native_bin::{self, Header, HEADER_BYTES};
use crate::io::{FormatKind, ProbeData};
use crate::probe::{sh_order, NonFinitePolicy, ProbeSet};
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

/// Input bytes per run of probes (8 MiB): large enough that per-run overhead (thread
/// hand-off, one converter call) is negligible, small enough for a bounded footprint.
pub const RUN_BYTES: usize = 8 << 20;

/// I/O buffer of the reader and the writer (1 MiB): fewer system calls than std's 8 KiB.
const IO_BUFFER: usize = 1 << 20;

/// Whether `convert input -o output` with `opts` can run as a stream: both files `PPVOL`,
/// no policy with a volume-wide report, and no change of frame for SH input. Reads the
/// input's header only; `Ok(None)` when it cannot stream, with the header and the target
/// encoding when it can.
pub fn streamable(
    input: &Path,
    output_kind: FormatKind,
    opts: &ConvertOptions,
) -> Result<Option<(Header, Encoding)>> {
    if output_kind != FormatKind::NativeBin || opts.dering.is_some() || opts.nonnegative {
        return Ok(None);
    }
    if opts.from.is_some_and(|k| k != FormatKind::NativeBin) {
        return Ok(None);
    }
    let f = File::open(input).map_err(|e| Error::io(input, e))?;
    let Some(h) = read_header(input, f)? else {
        return Ok(None);
    };
    let frame_change = sh_order(&h.encoding).is_some() && !h.convention.frame.is_canonical();
    // Irradiance SH to radiance is refused for the first probe with data in a band of
    // Â_l = 0; the in-memory path names that probe by its index in the file.
    let to = match &opts.to {
        Some(t) => t.clone(),
        None => Encoding::from_name(&h.encoding)?,
    };
    let stored = opts
        .signal
        .unwrap_or_else(|| crate::signal::default_signal(&h.convention, [&to]));
    let to_radiance = h.convention.signal == crate::probe::Signal::Irradiance
        && stored == crate::signal::StoredSignal::Radiance;
    if frame_change || to_radiance || h.count == 0 {
        return Ok(None);
    }
    Ok(Some((h, to)))
}

/// Converts the `PPVOL` volume `input` (whose checked header is `h`, from [`streamable`])
/// to `to`, writing `output` atomically as `PPVOL`, a run of probes at a time.
/// `progress` gets the probes finished.
pub fn convert_ppvol(
    input: &Path,
    h: &Header,
    output: &Path,
    to: &Encoding,
    opts: &ConvertOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<ConvertReport> {
    convert_ppvol_runs(input, h, output, to, opts, progress, RUN_BYTES)
}

/// [`convert_ppvol`] with runs of about `run_bytes` of input (tests use small runs).
pub(crate) fn convert_ppvol_runs(
    input: &Path,
    h: &Header,
    output: &Path,
    to: &Encoding,
    opts: &ConvertOptions,
    progress: &(dyn Fn(usize) + Sync),
    run_bytes: usize,
) -> Result<ConvertReport> {
    crate::probe::stored_coeffs(to)?;
    let from = check_header(input, h)?;
    let in_probe_bytes = h.coeffs_per_probe * h.value_bytes();
    let run_probes = (run_bytes / in_probe_bytes).max(1);
    let policy = opts.read.non_finite;
    let half = opts.write.half;

    let file = File::open(input).map_err(|e| Error::io(input, e))?;
    let mut r = BufReader::with_capacity(IO_BUFFER, file);
    let mut skip = vec![0u8; HEADER_BYTES as usize];
    r.read_exact(&mut skip).map_err(|e| Error::io(input, e))?;
    let mut mask = vec![0u8; h.mask_bytes()];
    r.read_exact(&mut mask).map_err(|e| Error::io(input, e))?;

    let dist =
        crate::encoding::loss::SignalDistance::of_map(&crate::encoding::Converter::new(&from, to));
    let mut loss = crate::encoding::loss::LossSummary::empty();
    let mut replaced = 0usize;
    let mut condition = 0.0f64;
    let mut rank_deficient = false;
    let mut out_header: Option<Header> = None;
    let mut err: Option<Error> = None;

    let written = crate::fsio::write_atomic_with(output, |w| {
        let mut first = 0usize;
        let mut raw = Vec::new();
        let mut spare = Vec::new();
        let mut vals = Vec::new();
        let mut out = Vec::new();
        let mut bytes = Vec::new();
        // The run being converted is read ahead of the next one on another thread.
        let read_run = |r: &mut BufReader<File>, first: usize, raw: &mut Vec<u8>| -> Result<()> {
            let n = run_probes.min(h.count - first);
            raw.resize(n * in_probe_bytes, 0);
            r.read_exact(raw).map_err(|e| Error::io(input, e))
        };
        let mut step = || -> Result<()> {
            read_run(&mut r, 0, &mut raw)?;
            while first < h.count {
                let n = run_probes.min(h.count - first);
                let next = first + n;
                let mut next_raw = std::mem::take(&mut spare);
                let (converted, ahead) = std::thread::scope(|s| {
                    let ahead = (next < h.count).then(|| {
                        let rr = &mut r;
                        let nr = &mut next_raw;
                        s.spawn(move || read_run(rr, next, nr))
                    });
                    let converted = convert_run(
                        input,
                        h,
                        &from,
                        &raw,
                        &mut vals,
                        &mut out,
                        first,
                        to,
                        opts.signal,
                        policy,
                        progress,
                        &dist,
                    );
                    (converted, ahead.map(|t| t.join().expect("reader thread")))
                });
                let (set, conv, rep, run_loss) = converted?;
                if let Some(l) = run_loss {
                    loss.merge(&l, first);
                }
                if let Some(a) = ahead {
                    a?;
                }
                replaced += rep;
                condition = condition.max(conv.condition);
                rank_deficient |= conv.rank_deficient;
                if out_header.is_none() {
                    let mut oh = h.clone();
                    oh.encoding = set.encoding.name().to_string();
                    oh.convention = set.convention;
                    oh.coeffs_per_probe = set.coeffs_per_probe;
                    oh.half = half;
                    w.write_all(&oh.to_bytes())
                        .map_err(|e| Error::io(output, e))?;
                    w.write_all(&mask).map_err(|e| Error::io(output, e))?;
                    out_header = Some(oh);
                }
                bytes.clear();
                native_bin::push_payload(
                    &mut bytes,
                    &set.coeffs,
                    set.coeffs_per_probe,
                    first,
                    half,
                )?;
                w.write_all(&bytes).map_err(|e| Error::io(output, e))?;
                out = set.coeffs;
                spare = std::mem::replace(&mut raw, next_raw);
                first = next;
            }
            if h.has_positions {
                // Positions are in the stored frame, which no streamed conversion changes.
                std::io::copy(&mut (&mut r).take(h.count as u64 * 12), w)
                    .map_err(|e| Error::io(output, e))?;
            }
            Ok(())
        };
        step().map_err(|e| {
            err = Some(e);
            std::io::Error::other("conversion failed")
        })
    });
    if let Some(e) = err {
        return Err(e);
    }
    written?;
    let from_encoding = h.encoding.clone();
    Ok(ConvertReport {
        probes: h.count,
        from_format: FormatKind::NativeBin.name().to_string(),
        from_encoding,
        to_encoding: to.name().to_string(),
        signal: crate::signal::describe(&out_header.as_ref().expect("at least one run").convention),
        condition,
        rank_deficient,
        replaced_non_finite: replaced,
        dering: None,
        nonnegative: None,
        projection_loss: (loss.probes > 0).then_some(loss),
    })
}

/// Converts one run of stored payload bytes (probes `first..`) to `to` with the
/// in-memory path's per-probe transform. Non-finite values are rejected or zeroed
/// here, so an error names the probe's index in the whole file. `vals` and `out` are
/// buffers kept from run to run (the converted set's coefficients are `out`'s, to be
/// given back): a fresh allocation per run costs page faults and the kernel's zeroing
/// of every page, which `perf` put at a third of a streamed conversion's time.
#[allow(clippy::too_many_arguments)]
fn convert_run(
    input: &Path,
    h: &Header,
    from: &Encoding,
    raw: &[u8],
    vals: &mut Vec<f32>,
    out: &mut Vec<f32>,
    first: usize,
    to: &Encoding,
    signal: Option<crate::signal::StoredSignal>,
    policy: NonFinitePolicy,
    progress: &(dyn Fn(usize) + Sync),
    dist: &crate::encoding::loss::SignalDistance,
) -> Result<(
    ProbeSet,
    crate::encoding::Converter,
    usize,
    Option<crate::encoding::loss::LossSummary>,
)> {
    let cpp = h.coeffs_per_probe;
    let replaced = finite_values(input, raw, h.half, cpp, first, policy, vals)?;
    // The metadata was checked once by `convert_ppvol_runs`, the values just above.
    let set = ProbeSet {
        encoding: from.clone(),
        convention: h.convention,
        coeffs: std::mem::take(vals),
        coeffs_per_probe: cpp,
        positions: None,
    };
    // The in-memory path's steps, in its order (convert::convert_file), with
    // convert::convert_data's own steps written out to convert into `out`.
    let data = crate::convert::canonical(ProbeData::Set(set))?;
    let data = crate::convert::stored_signal(data, to, signal)?;
    let ProbeData::Set(mut set) = crate::convert::canonical(data)? else {
        unreachable!("a probe set stays a probe set")
    };
    let conv = crate::encoding::Converter::new(&set.encoding, to);
    let mut o = std::mem::take(out);
    o.resize(set.probe_count() * to.coeffs_per_probe(), 0.0);
    conv.apply_par(&set.coeffs, &mut o, progress);
    let loss = dist.summarise(&set.coeffs, &o);
    *vals = std::mem::take(&mut set.coeffs);
    let ProbeData::Set(set) = crate::convert::with_coeffs(ProbeData::Set(set), to, o)? else {
        unreachable!("a probe set converts to a probe set")
    };
    Ok((set, conv, replaced, loss))
}

/// Decodes one run of stored payload bytes (probes `first..`, `cpp` values each) into
/// `vals`, rejecting or zeroing non-finite values under `policy` as the in-memory reader
/// does (an error names the probe by its index in the whole file). Returns the number
/// of values zeroed.
pub(crate) fn finite_values(
    input: &Path,
    raw: &[u8],
    half: bool,
    cpp: usize,
    first: usize,
    policy: NonFinitePolicy,
    vals: &mut Vec<f32>,
) -> Result<usize> {
    native_bin::decode_payload(raw, half, vals);
    let mut replaced = 0;
    for (i, x) in vals.iter_mut().enumerate() {
        if !x.is_finite() {
            match policy {
                NonFinitePolicy::Reject => {
                    return Err(Error::NonFinite {
                        at: Location::new(
                            input,
                            format!("probe {}, coefficient {}", first + i / cpp, i % cpp),
                        ),
                        found: format!("{x}"),
                    })
                }
                NonFinitePolicy::Zero => {
                    *x = 0.0;
                    replaced += 1;
                }
            }
        }
    }
    Ok(replaced)
}

/// The checked header of `f`, the open file `input`; `None` when it is not a `.ppvol`
/// file (no magic).
pub(crate) fn read_header(input: &Path, mut f: File) -> Result<Option<Header>> {
    let len = f.metadata().map_err(|e| Error::io(input, e))?.len();
    let mut head = Vec::with_capacity(HEADER_BYTES as usize);
    (&mut f)
        .take(u64::from(HEADER_BYTES))
        .read_to_end(&mut head)
        .map_err(|e| Error::io(input, e))?;
    if !head.starts_with(&native_bin::MAGIC) {
        return Ok(None);
    }
    native_bin::parse_header(input, &head, len).map(Some)
}

/// The checks of the in-memory reader that depend on a `.ppvol` header alone: the grid
/// (for a volume) and the per-set checks (encoding known, values per probe, convention),
/// run on no probes. Returns the stored encoding.
pub(crate) fn check_header(input: &Path, h: &Header) -> Result<Encoding> {
    if h.is_volume {
        check_grid(input, h)?;
    }
    Ok(ProbeSet::new_checked(
        h.encoding.clone(),
        h.convention,
        Vec::new(),
        h.coeffs_per_probe,
        None,
        input,
        NonFinitePolicy::Reject,
    )?
    .0
    .encoding)
}

/// The grid checks of [`crate::probe::ProbeVolume::new`] that do not need the payload.
pub(crate) fn check_grid(input: &Path, h: &Header) -> Result<()> {
    if h.origin.iter().any(|v| !v.is_finite()) {
        return Err(Error::input(
            input,
            "origin",
            "finite numbers",
            format!("{:?}", h.origin),
        ));
    }
    if h.spacing.iter().any(|v| !v.is_finite() || *v <= 0.0) {
        return Err(Error::input(
            input,
            "spacing",
            "finite positive numbers",
            format!("{:?}", h.spacing),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::convert::ConvertOptions;
    use crate::io::native_bin;
    use crate::probe::{AxisOrder, Convention, Frame, ProbeVolume};

    /// Deterministic values in [-1, 1) (xorshift64*).
    fn values(seed: u64, n: usize) -> Vec<f32> {
        crate::testutil::xorshift64star(seed)
            .take(n)
            .map(|r| ((r >> 40) as f32 / (1u64 << 23) as f32) - 1.0)
            .collect()
    }

    fn dir(tag: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("probepack-stream-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// A 5×3×7 SH3 volume in `convention` with every 7th probe invalid, written as PPVOL.
    fn volume_file(path: &Path, convention: Convention, half: bool, nan_at: Option<usize>) {
        let dims = [5u32, 3, 7];
        let n = 5 * 3 * 7;
        let mut c = values(7, n * 27);
        let set = ProbeSet::new("sh3", convention, c.clone(), 27, None).unwrap();
        let valid = (0..n).map(|i| i % 7 != 3).collect();
        let v = ProbeVolume::new(
            set,
            dims,
            [0.5, -1.0, 2.0],
            [0.25, 0.5, 1.0],
            AxisOrder::Xyz,
            valid,
            path,
        )
        .unwrap();
        let mut bytes = native_bin::encode(&ProbeData::Volume(v), half).unwrap();
        if let Some(i) = nan_at {
            // Corrupt one stored value after encoding (the writer refuses NaN).
            let at = HEADER_BYTES as usize + n.div_ceil(8) + i * if half { 2 } else { 4 };
            if half {
                bytes[at..at + 2].copy_from_slice(&half::f16::NAN.to_bits().to_le_bytes());
            } else {
                bytes[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
            }
            c[i] = f32::NAN;
        }
        std::fs::write(path, bytes).unwrap();
    }

    /// The in-memory path of `convert`: the same probes from our JSON format (which never
    /// streams) to PPVOL.
    fn in_memory(input: &Path, to: &Encoding, opts: &ConvertOptions) -> Result<Vec<u8>> {
        let bytes = std::fs::read(input).unwrap();
        let loaded = native_bin::read(input, &bytes, &opts.read)?;
        let json = input.with_extension("json");
        crate::io::write(
            &json,
            FormatKind::NativeJson,
            &loaded.data,
            &Default::default(),
        )?;
        let out = input.with_extension("in-memory.ppvol");
        let opts = ConvertOptions {
            to: Some(to.clone()),
            ..opts.clone()
        };
        crate::convert::convert_file(&json, &out, &opts, &|_| {})?;
        let b = std::fs::read(&out).unwrap();
        std::fs::remove_file(&out).unwrap();
        std::fs::remove_file(&json).unwrap();
        Ok(b)
    }

    fn streamed(
        input: &Path,
        output: &Path,
        to: &Encoding,
        opts: &ConvertOptions,
        run: usize,
    ) -> Result<Vec<u8>> {
        let (h, _) = streamable(input, FormatKind::NativeBin, opts)?.expect("streamable");
        convert_ppvol_runs(input, &h, output, to, opts, &|_| {}, run)?;
        Ok(std::fs::read(output).unwrap())
    }

    #[test]
    fn streamed_bytes_equal_the_in_memory_path_for_any_run_size_and_thread_count() {
        let d = dir("same");
        let cases = [
            (Convention::canonical(), false, "ad-rbf"),
            (Convention::canonical(), true, "ad-ycocg"),
            (Convention::prescaled(Frame::Y_UP_RIGHT), false, "sh3"),
            (Convention::canonical(), false, "sh2"),
        ];
        for (k, (conv, half, to)) in cases.into_iter().enumerate() {
            let input = d.join(format!("in{k}.ppvol"));
            volume_file(&input, conv, half, None);
            let to = Encoding::from_name(to).unwrap();
            for out_half in [false, true] {
                let mut opts = ConvertOptions::default();
                opts.write.half = out_half;
                let want = in_memory(&input, &to, &opts).unwrap();
                // 27 values × 4 bytes per probe: runs of 1, 2, 17 and all 105 probes.
                for run in [1, 200, 17 * 108, RUN_BYTES] {
                    for threads in [1, 2] {
                        let pool = rayon::ThreadPoolBuilder::new()
                            .num_threads(threads)
                            .build()
                            .unwrap();
                        let out = d.join(format!("out{k}.ppvol"));
                        let got = pool
                            .install(|| streamed(&input, &out, &to, &opts, run))
                            .unwrap();
                        assert!(
                            got == want,
                            "case {k}, half {out_half}, run {run}, threads {threads}"
                        );
                    }
                }
            }
        }
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_nan_in_a_later_run_is_named_as_the_in_memory_reader_names_it() {
        let d = dir("nan");
        let input = d.join("in.ppvol");
        // Value 27·50 + 4: probe 50, coefficient 4, in run 25 of runs of 2 probes.
        volume_file(&input, Convention::canonical(), false, Some(27 * 50 + 4));
        let to = Encoding::from_name("ad-rbf").unwrap();
        let opts = ConvertOptions::default();
        let want = in_memory(&input, &to, &opts).unwrap_err().to_string();
        let out = d.join("out.ppvol");
        let got = streamed(&input, &out, &to, &opts, 216)
            .unwrap_err()
            .to_string();
        assert_eq!(got, want);
        assert!(got.contains("probe 50, coefficient 4"), "{got}");
        assert!(!out.exists(), "no output after a failed stream");
        let leftovers = std::fs::read_dir(&d).unwrap().count();
        assert_eq!(leftovers, 1, "only the input is left");
        // Zeroed under the sanitize policy, as in memory.
        let mut opts = ConvertOptions::default();
        opts.read.non_finite = NonFinitePolicy::Zero;
        let want = in_memory(&input, &to, &opts).unwrap();
        assert_eq!(streamed(&input, &out, &to, &opts, 216).unwrap(), want);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn frame_changes_policies_and_other_formats_do_not_stream() {
        let d = dir("no");
        let input = d.join("in.ppvol");
        let mut left = Convention::canonical();
        left.frame = Frame::Y_UP_LEFT;
        volume_file(&input, left, false, None);
        let opts = ConvertOptions::default();
        assert!(streamable(&input, FormatKind::NativeBin, &opts)
            .unwrap()
            .is_none());
        volume_file(&input, Convention::canonical(), false, None);
        assert!(streamable(&input, FormatKind::NativeBin, &opts)
            .unwrap()
            .is_some());
        assert!(streamable(&input, FormatKind::NativeJson, &opts)
            .unwrap()
            .is_none());
        let nn = ConvertOptions {
            nonnegative: true,
            ..ConvertOptions::default()
        };
        assert!(streamable(&input, FormatKind::NativeBin, &nn)
            .unwrap()
            .is_none());
        // A damaged header is an error, as in memory.
        let mut b = std::fs::read(&input).unwrap();
        b.truncate(b.len() - 1);
        std::fs::write(&input, &b).unwrap();
        let e = streamable(&input, FormatKind::NativeBin, &opts)
            .unwrap_err()
            .to_string();
        let want = native_bin::read(&input, &b, &opts.read)
            .unwrap_err()
            .to_string();
        assert_eq!(e, want);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
