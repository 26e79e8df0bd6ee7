//! The `probepack` command line: a thin layer over the library (ripgrep style: typed
//! errors in the library, `anyhow` only here). It parses the arguments into the
//! library's typed options, calls one library function per command, and prints.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use probepack::progress::Event;
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "probepack",
    version,
    about = "Convert, pack and measure light-probe encodings"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Convert probe data between formats and encodings (exact least-squares cross-projection).
    Convert {
        /// Input file (engine SH formats, our .ppvol/.json, a raw-layout JSON like room.json, .exr).
        input: PathBuf,
        /// Output file; its extension picks the format unless --to-format is given.
        #[arg(short, long)]
        output: PathBuf,
        /// Input format (detected from extension or magic where unambiguous): unity-json, unity-yaml, unity-shader, filament, threejs, gltf, babylon-env, babylon-json, godot, native-json, native-bin, raw-layout, exr-volume, source-cube, unreal-voxels.
        #[arg(long)]
        from: Option<String>,
        /// Target encoding.
        #[arg(long, value_parser = probepack::encoding::Encoding::from_stored_name, help = format!("Target encoding ({}).", probepack::names::stored_encoding_names()))]
        to: Option<probepack::encoding::Encoding>,
        /// Output format (unity-json, unity-shader, filament, threejs, gltf, babylon-env, godot, native-json, native-bin, raw-layout, exr-volume).
        #[arg(long)]
        to_format: Option<String>,
        /// Filament sh.txt is NOT x-mirrored (cmgen --no-mirror); applies to reading and writing.
        #[arg(long)]
        filament_no_mirror: bool,
        /// Store native binary payloads as f16 (.ppvol / native-bin only; an error for other outputs).
        #[arg(long)]
        half: bool,
        /// Dering SH input before converting: hanning:W, lanczos:W (W in bands), or auto / auto-lanczos (per probe, the mildest window that makes it non-negative); the cost is reported.
        #[arg(long)]
        dering: Option<String>,
        /// Refit the output with non-negative least squares where it goes negative (bases with non-negative weights); the cost is reported.
        #[arg(long)]
        nonnegative: bool,
        /// Replace NaN/Inf input values with 0 and count them (default: an error).
        #[arg(long)]
        sanitize: bool,
        /// Signal to store and measure: radiance, irradiance or irradiance-over-pi (default: irradiance for targets evaluated without a convolution, i.e. every non-SH encoding, when the input is radiance; else the input's signal; formats/signal.md).
        #[arg(long)]
        signal: Option<String>,
        /// No progress bar and no summary (errors are still printed).
        #[arg(long, short)]
        quiet: bool,
    },
    /// Pack probe data into GPU textures (DDS or KTX2) with a manifest, then decode the written files and record the error.
    Pack {
        /// Input file (any format `convert` reads).
        input: PathBuf,
        /// Output folder (created if missing).
        #[arg(short, long)]
        output: PathBuf,
        /// Input format (detected from extension or magic where unambiguous): unity-json, unity-yaml, unity-shader, filament, threejs, gltf, babylon-env, babylon-json, godot, native-json, native-bin, raw-layout, exr-volume, source-cube, unreal-voxels.
        #[arg(long)]
        from: Option<String>,
        /// Encoding to pack.
        #[arg(long, default_value = "ad-rbf", value_parser = probepack::encoding::Encoding::from_stored_name, help = format!("Encoding to pack ({}).", probepack::names::stored_encoding_names()))]
        encoding: probepack::encoding::Encoding,
        /// Texture format.
        #[arg(long, default_value = "bc6h", help = format!("Texture format: {}.", probepack::pack::Storage::names()))]
        texture: probepack::pack::Storage,
        /// Container.
        #[arg(long, default_value = "dds", help = format!("Container: {}.", probepack::container::ContainerKind::names()))]
        container: probepack::container::ContainerKind,
        /// Encoder effort (BC1: fast/default = range fit, best = cluster fit).
        #[arg(long, default_value = "default", help = format!("Encoder effort: {} (BC1: fast/default = range fit, best = cluster fit).", probepack::pack::Profile::names()))]
        profile: probepack::pack::Profile,
        /// BC1 transfer: linear or sqrt.
        #[arg(long, default_value = "linear")]
        transfer: probepack::codec::Transfer,
        /// Name stem of the written files (default: the input's file stem).
        #[arg(long)]
        name: Option<String>,
        /// Directions per probe for the error measurement (1 to 2^20).
        #[arg(long, default_value_t = probepack::metrics::DEFAULT_DIRECTIONS, value_parser = parse_directions)]
        directions: usize,
        /// Replace NaN/Inf input values with 0 and count them (default: an error).
        #[arg(long)]
        sanitize: bool,
        /// Error budget, e.g. rel-rmse-p95=0.02[,negative-fraction-max=0.01]: pack the cheapest candidate (bytes per probe, then values fetched per lookup) whose decoded textures meet it; --encoding and --texture are then ignored. A between- prefix (between-rel-rmse-p95=0.05) limits the error between probes (formats/between.md); with --per-brick a brick- prefix caps every brick.
        #[arg(long)]
        budget: Option<String>,
        /// Budget candidates as ENCODING:TEXTURE pairs (default: every default encoding x bc1, bc6h, bc6h-signed, r11g11b10f, rgb9e5, rgba16f, rgba32f).
        #[arg(long, value_delimiter = ',')]
        candidates: Vec<String>,
        /// With --budget: choose per brick of N×N×N probes (N a multiple of 4; default 4, bricks share boundary probes) instead of per volume; constant bricks are stored as one value.
        #[arg(long, value_name = "N", num_args = 0..=1, default_missing_value = "4")]
        per_brick: Option<u32>,
        /// Signal to store and measure: radiance, irradiance or irradiance-over-pi (default: irradiance for targets evaluated without a convolution, i.e. every non-SH encoding (with --budget: any candidate), when the input is radiance; else the input's signal; formats/signal.md).
        #[arg(long)]
        signal: Option<String>,
        /// Fit non-negative coefficients (exact over the sphere; ambient-cube, ad-linear, ad-cos2, ad-rbf, sgN): no bias in unsigned storages, no ringing below zero. With --budget, each candidate that supports it is also tried with this fit. Not with --per-brick.
        #[arg(long)]
        nonnegative: bool,
        /// Texture layout: per-lobe (one texture per lobe or coefficient), or antipodal (ambient-cube and the ad-* encodings: each antipodal pair of lobes in one texture of twice the depth, half the texture fetches per lookup; formats/pack-layouts.md). Not with --budget or --per-brick, nor for a single-chroma scene.
        #[arg(long, default_value = "per-lobe")]
        layout: probepack::pack::Layout,
        /// No progress bar and no summary (errors are still printed).
        #[arg(long, short)]
        quiet: bool,
    },
    /// Recompute the error of a packed volume from its files against the original input; exit 1 when a threshold is exceeded (0 pass, 2 bad input).
    Validate {
        /// The original input (as given to `pack`).
        input: PathBuf,
        /// The manifest written by `pack`.
        manifest: PathBuf,
        /// Input format (detected where unambiguous; the names `convert --help` lists).
        #[arg(long)]
        from: Option<String>,
        /// Largest relative RMSE (RMSE over the mean reference).
        #[arg(long, value_parser = parse_threshold, allow_negative_numbers = true)]
        max_rel_rmse: Option<f64>,
        /// Largest absolute error.
        #[arg(long, value_parser = parse_threshold, allow_negative_numbers = true)]
        max_abs: Option<f64>,
        /// Largest fraction of directions with a negative reconstruction.
        #[arg(long, value_parser = parse_threshold, allow_negative_numbers = true)]
        max_negative_fraction: Option<f64>,
        /// Apply the thresholds to every probe (the maximum over probes) instead of the mean.
        #[arg(long)]
        per_probe: bool,
        /// Limits in the --budget syntax, on the total error: [between-]METRIC-STAT=VALUE[,…], e.g. between-rel-rmse-p95=0.05 (between: inside the cells, formats/between.md).
        #[arg(long)]
        check: Option<String>,
        /// Directions per probe (1 to 2^20).
        #[arg(long, default_value_t = probepack::metrics::DEFAULT_DIRECTIONS, value_parser = parse_directions)]
        directions: usize,
        /// The signal the manifest must store (radiance, irradiance or irradiance-over-pi); the error is measured on the signal the manifest records.
        #[arg(long)]
        signal: Option<String>,
        /// Print the JSON summary on stdout.
        #[arg(long)]
        json: bool,
        /// Replace NaN/Inf input values with 0 (as `pack --sanitize` did).
        #[arg(long)]
        sanitize: bool,
        /// Print nothing on stderr but errors (the exit code says the verdict).
        #[arg(long, short)]
        quiet: bool,
    },
    /// Print the lookup shader of a packed layout (WGSL, or HLSL/GLSL/MSL translated by naga), validated by naga.
    Shader {
        /// Encoding (as for `pack`).
        #[arg(long, required_unless_present = "manifest")]
        encoding: Option<String>,
        /// Texture format (as for `pack`).
        #[arg(long, required_unless_present = "manifest")]
        texture: Option<String>,
        /// BC1 transfer: linear or sqrt (default linear).
        #[arg(long)]
        transfer: Option<String>,
        /// The single-chroma layout (one scalar field times a chroma).
        #[arg(long)]
        mono: bool,
        /// The per-brick layout: brick indirection over one atlas of ENCODING/TEXTURE and constant bricks of ENCODING (use --manifest for a mixed per-brick pack).
        #[arg(long)]
        per_brick: bool,
        /// Texture layout, as for `pack --layout`: per-lobe or antipodal.
        #[arg(long)]
        layout: Option<String>,
        /// Take encoding, texture, transfer and layout from a manifest written by `pack`.
        #[arg(long)]
        manifest: Option<PathBuf>,
        /// Output language: wgsl, hlsl, glsl, msl.
        #[arg(long, default_value = "wgsl")]
        lang: String,
    },
    /// Report error against run time for candidate encodings x storages; writes a table, JSON, CSV, Markdown, an SVG plot and PNG heat maps.
    Report {
        /// Input: probe data in any format `convert` reads, or an HDR environment map (.hdr, .exr lat-long or cross).
        input: PathBuf,
        /// Output folder (created if missing).
        #[arg(short, long)]
        output: PathBuf,
        /// Input format; `envmap` forces an HDR environment map.
        #[arg(long)]
        from: Option<String>,
        /// Candidate encodings.
        #[arg(long, value_delimiter = ',', help = format!("Candidate encodings (default: {}).", probepack::encoding::DEFAULT_CANDIDATES.join(", ")))]
        encodings: Vec<probepack::encoding::Encoding>,
        /// Candidate storages (default: rgba32f, rgba16f, r11g11b10f, rgb9e5, bc6h, bc6h-signed, bc1).
        #[arg(long, value_delimiter = ',')]
        storages: Vec<probepack::pack::Storage>,
        /// Directions per probe (1 to 2^20).
        #[arg(long, default_value_t = 512, value_parser = parse_directions)]
        directions: usize,
        /// Encoder profiles, each a candidate for the compressed storages: fast, default, best (default: pack's default).
        #[arg(
            long,
            alias = "profile",
            value_delimiter = ',',
            default_value = "default"
        )]
        profiles: Vec<String>,
        /// Signal to store and measure: radiance, irradiance or irradiance-over-pi (default: per candidate, what convert and pack store; for an HDR map, the exact irradiance).
        #[arg(long)]
        signal: Option<String>,
        /// Engine layouts measured next to the storages, for the sh2/sh3 candidates: unity-apv-l1 (sh2), unity-apv-l2, unreal-vlm (sh3), or none (default: all).
        #[arg(long, value_delimiter = ',')]
        peers: Vec<String>,
        /// Per-probe normalised layouts, each a candidate per profile: norm-bc6h, norm-bc6h-signed (an R16F scale texture times the coefficients over it in BC6H), norm-ycocg-chroma-bc1 (ad-ycocg: Co/Y, Cg/Y in BC1), or none (default: all).
        #[arg(long, value_delimiter = ',')]
        normalised: Vec<String>,
        /// Lookups per timed GPU pass of each candidate's shader (the `gpu ns` column; 0: not timed). Default: 4096 on a hardware adapter, not timed on a software one (lavapipe, where it costs seconds of CPU); given, also timed there. Without a usable adapter the column says n/a and why.
        #[arg(long, value_parser = clap::value_parser!(u32).range(0..=1 << 22))]
        gpu_lookups: Option<u32>,
        /// Also render each candidate's middle z-slice as lit spheres through its shader: preview_*_{reference,packed,difference}.png (volumes; needs a GPU adapter).
        #[arg(long)]
        preview: bool,
        /// Also measure ambient-cube and the ad-* encodings in the antipodal layout (`pack --layout antipodal`: half the texture fetches), as rows antipodal-STORAGE.
        #[arg(long)]
        antipodal: bool,
        /// Print the JSON report on stdout instead of the table.
        #[arg(long)]
        json: bool,
        /// Replace NaN/Inf input values with 0 and count them (default: an error).
        #[arg(long)]
        sanitize: bool,
        /// No progress bar and no table (the files are still written; --json still prints).
        #[arg(long, short)]
        quiet: bool,
    },
    /// Run the numerical-stability battery (stiff and extreme cases); exit 1 if any fails.
    Check {
        /// Print JSON (schema: formats/check-json.md) instead of the table.
        #[arg(long)]
        json: bool,
        /// Print only the failing cases (nothing when all pass; the exit code says the verdict).
        #[arg(long, short)]
        quiet: bool,
    },
    /// Print the SH-reproduction metric ||P(SH<-B) P(B<-SH) - I||_F of every basis next to the published table.
    Table {
        /// SH orders (1..9), comma separated or ranges: 2..5, 2,3,9.
        #[arg(long, default_value = "2..5")]
        orders: String,
        /// Bases (default: ambient-cube, ad-linear, ad-cos2, ad-rbf, ad-rbf-talk, ad-rgb).
        #[arg(long, value_delimiter = ',')]
        bases: Vec<String>,
        /// Also print the cumulative form sqrt(sum_{k<=n} e_k^2) used by the published icosahedral rows.
        #[arg(long)]
        cumulative: bool,
        /// Print JSON: [{"basis","order","plain","cumulative","published"}].
        #[arg(long)]
        json: bool,
    },
    /// Run the jobs of a jobs file (formats/batch.md) on all cores, each as its own process, skipping unchanged jobs (content-addressed cache); exit 1 if any job failed.
    Batch {
        /// The jobs file (JSON).
        jobs: PathBuf,
        /// Jobs at a time (default: the number of cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Run every job, neither reading nor writing the cache.
        #[arg(long)]
        no_cache: bool,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
}

/// Reader options of `--sanitize`.
fn read_options(sanitize: bool) -> probepack::io::ReadOptions {
    probepack::io::ReadOptions {
        non_finite: if sanitize {
            probepack::probe::NonFinitePolicy::Zero
        } else {
            probepack::probe::NonFinitePolicy::Reject
        },
        ..Default::default()
    }
}

/// `--directions`: a count in `metrics::DIRECTIONS_RANGE` (0 would measure nothing).
fn parse_directions(s: &str) -> Result<usize, String> {
    let n: usize = s
        .parse()
        .map_err(|_| format!("expected a whole number of directions, found '{s}'"))?;
    probepack::metrics::check_directions("--directions", n).map_err(|e| e.to_string())
}

/// A threshold: finite and non-negative (NaN or a negative value would switch the
/// check off or make it fail whatever the files hold).
fn parse_threshold(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("expected a number, found '{s}'"))?;
    probepack::metrics::check_threshold("threshold", v).map_err(|e| e.to_string())
}

/// A list of layouts given to `flag` (`report --peers`, `--normalised`): `none` alone
/// for no layouts, or the names, each parsed by `parse`; `None` when none was given
/// (the default list stays).
fn layout_list<T>(
    names: &[String],
    flag: &str,
    parse: impl Fn(&str) -> probepack::Result<T>,
) -> Result<Option<Vec<T>>> {
    if names.iter().any(|p| p == "none") {
        if names.len() > 1 {
            anyhow::bail!("{flag}: 'none' cannot be combined with other layouts");
        }
        return Ok(Some(Vec::new()));
    }
    if names.is_empty() {
        return Ok(None);
    }
    names
        .iter()
        .map(|p| parse(p).with_context(|| flag.to_string()))
        .collect::<Result<_>>()
        .map(Some)
}

/// `--signal`, parsed (an unknown name is an error naming the flag and the choices).
fn parse_signal(s: Option<&str>) -> Result<Option<probepack::signal::StoredSignal>> {
    Ok(s.map(probepack::signal::StoredSignal::from_name)
        .transpose()?)
}

/// Draws the library's progress events on stderr, one bar per phase (steps done of the
/// phase's total, elapsed time, the last step's name), only when stderr is a terminal
/// and never with --quiet. A phase of unknown length (total 0) is a spinner.
struct Bar {
    enabled: bool,
    bar: std::sync::Mutex<Option<indicatif::ProgressBar>>,
}

impl Bar {
    fn new(quiet: bool) -> Bar {
        Bar {
            enabled: !quiet && std::io::stderr().is_terminal(),
            bar: std::sync::Mutex::new(None),
        }
    }

    fn event(&self, e: Event<'_>) {
        if !self.enabled {
            return;
        }
        let mut bar = self.bar.lock().unwrap_or_else(|p| p.into_inner());
        match e {
            Event::Begin { phase, total } => {
                if let Some(b) = bar.take() {
                    b.finish_and_clear();
                }
                let (b, template) = if total == 0 {
                    (
                        indicatif::ProgressBar::new_spinner(),
                        "{prefix} {spinner} {pos} {elapsed} {wide_msg}",
                    )
                } else {
                    (
                        indicatif::ProgressBar::new(total),
                        "{prefix} {bar:30} {pos}/{len} {elapsed} {wide_msg}",
                    )
                };
                b.set_style(
                    indicatif::ProgressStyle::with_template(template).expect("a valid template"),
                );
                b.set_prefix(phase.to_string());
                b.enable_steady_tick(std::time::Duration::from_millis(1000));
                *bar = Some(b);
            }
            Event::Advance { n, item } => {
                if let Some(b) = bar.as_ref() {
                    b.inc(n);
                    if !item.is_empty() {
                        b.set_message(item.to_string());
                    }
                }
            }
            Event::End => {
                if let Some(b) = bar.take() {
                    b.finish_and_clear();
                }
            }
        }
    }
}

fn report_out(
    data: &probepack::report::Input,
    input: &std::path::Path,
    output: &std::path::Path,
    opts: &probepack::report::ReportOptions,
    json: bool,
    quiet: bool,
) -> Result<()> {
    let name = input
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let bar = Bar::new(quiet);
    let r = probepack::report::run_with(data, &name, opts, &|e| bar.event(e))?;
    let files = probepack::report::write_outputs(output, &r)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else if !quiet {
        print!("{}", probepack::report::render_text(&r));
    }
    if let Some(why) = &r.preview_na {
        eprintln!("no preview images: {why}");
    }
    if !quiet {
        eprintln!("wrote {} files into {}", files.len(), output.display());
    }
    Ok(())
}

/// Lookups per timed GPU pass of `report` on a hardware adapter, by default.
const DEFAULT_GPU_LOOKUPS: usize = 4096;

fn main() {
    // The GPU work is headless: Mesa's device-select Vulkan layer (an implicit layer)
    // orders adapters for a display and, without a session, prints "XDG_RUNTIME_DIR is
    // invalid" on stderr. Off for this process unless the user set it; set before any
    // thread starts.
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    // SIGINT, SIGTERM and SIGHUP remove this run's temporary files and folders (its
    // outputs stay as they were before the run) and exit 130.
    let _ = ctrlc::set_handler(|| probepack::fsio::exit_removing_temporaries(130));
    if let Err(e) = run() {
        // The chain, without causes that the message before already quotes.
        let mut msg = String::new();
        for cause in e.chain() {
            let c = cause.to_string();
            if !msg.ends_with(&c) {
                if !msg.is_empty() {
                    msg.push_str(": ");
                }
                msg.push_str(&c);
            }
        }
        eprintln!("probepack: {msg}");
        std::process::exit(2);
    }
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Convert {
            input,
            output,
            from,
            to,
            to_format,
            filament_no_mirror,
            half,
            dering,
            nonnegative,
            sanitize,
            signal,
            quiet,
        } => {
            use probepack::io::{FormatKind, ReadOptions, WriteOptions};
            let opts = probepack::convert::ConvertOptions {
                from: from.as_deref().map(FormatKind::from_name).transpose()?,
                to,
                to_format: to_format
                    .as_deref()
                    .map(FormatKind::from_name)
                    .transpose()?,
                read: ReadOptions {
                    filament_mirrored: !filament_no_mirror,
                    ..read_options(sanitize)
                },
                write: WriteOptions {
                    filament_mirrored: !filament_no_mirror,
                    half,
                },
                dering: dering
                    .as_deref()
                    .map(probepack::convert::Dering::parse)
                    .transpose()?,
                nonnegative,
                signal: parse_signal(signal.as_deref())?,
            };
            let bar = Bar::new(quiet);
            bar.event(Event::Begin {
                phase: "probes",
                total: 0,
            });
            let report =
                probepack::convert::convert_file_with(&input, &output, &opts, &|e| bar.event(e))?;
            bar.event(Event::End);
            if quiet {
                return Ok(());
            }
            for (what, unit, c) in [
                ("dering", "probe channels", report.dering),
                ("non-negative refit", "probes", report.nonnegative),
            ] {
                if let Some(c) = c {
                    eprintln!(
                        "{what}: {} {unit} changed, RMS change mean {:.3e} max {:.3e}; minimum {:.3e} -> {:.3e}",
                        c.changed, c.mean_rms_change, c.max_rms_change, c.min_before, c.min_after
                    );
                }
            }
            eprintln!(
                "{}: {} probes {} -> {} storing {} (condition {:.3}{}){}; wrote {}",
                input.display(),
                report.probes,
                report.from_encoding,
                report.to_encoding,
                report.signal,
                report.condition,
                if report.rank_deficient {
                    ", rank deficient: least-squares minimum-norm solve"
                } else {
                    ""
                },
                if report.replaced_non_finite > 0 {
                    format!(
                        ", {} non-finite values replaced by 0",
                        report.replaced_non_finite
                    )
                } else {
                    String::new()
                },
                output.display()
            );
            match report.projection_loss {
                // Below 1e-12 is the quadrature's rounding of an exact representation.
                Some(l) if l.max >= 1e-12 => eprintln!(
                    "projection loss (exact, relative L2 of the stored signal): mean {:.3e}, max {:.3e} at probe {}",
                    l.mean, l.max, l.max_probe
                ),
                Some(_) => eprintln!("projection loss: none (below 1e-12: the target holds the input's signal exactly)"),
                None => {}
            }
        }
        Cmd::Pack {
            input,
            output,
            from,
            encoding,
            texture,
            container,
            profile,
            transfer,
            name,
            directions,
            sanitize,
            budget,
            candidates,
            per_brick,
            signal,
            nonnegative,
            layout,
            quiet,
        } => {
            use probepack::pack::PackOptions;
            let opts = probepack::pack::pipeline::PackFileOptions {
                from: from
                    .as_deref()
                    .map(probepack::io::FormatKind::from_name)
                    .transpose()?,
                read: read_options(sanitize),
                encoding,
                pack: PackOptions::with_profile(texture, profile, transfer),
                container,
                profile,
                directions,
                budget: budget
                    .as_deref()
                    .map(probepack::budget::Budget::parse)
                    .transpose()?,
                candidates: if candidates.is_empty() {
                    probepack::pack::pipeline::default_candidates()
                } else {
                    candidates
                        .iter()
                        .map(|c| probepack::pack::pipeline::parse_candidate(c))
                        .collect::<Result<Vec<_>, _>>()?
                },
                per_brick,
                signal: parse_signal(signal.as_deref())?,
                nonnegative,
                layout,
            };
            let stem = name.unwrap_or_else(|| {
                input
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "volume".into())
            });
            let in_memory = match probepack::pack::stream::plan(&input, &opts)? {
                probepack::pack::stream::Streaming::InMemory(why) => why,
                probepack::pack::stream::Streaming::Plan(_) => None,
            };
            let bar = Bar::new(quiet);
            let (path, m) =
                probepack::pack_file_with(&input, &output, &stem, &opts, &|e| bar.event(e))?;
            let e = m.error.as_ref().context("no error summary")?;
            if quiet {
                return Ok(());
            }
            if m.bricks.is_some() {
                eprintln!(
                    "{}: per-brick pack ({}) of {:?} probes; wrote {}",
                    input.display(),
                    m.container,
                    m.dims,
                    path.display()
                );
            } else {
                eprintln!(
                    "{}: {} {} textures ({} {}) of {:?} probes; wrote {}",
                    input.display(),
                    m.textures.len(),
                    m.encoding,
                    m.storage,
                    m.container,
                    m.dims,
                    path.display()
                );
            }
            eprintln!(
                "  stored signal: {} (scale {})",
                m.convention["signal"].as_str().unwrap_or("?"),
                m.convention["scale"]
            );
            if let Some(why) = in_memory {
                eprintln!("  held in memory, not streamed: {why}");
            }
            if let Some(b) = &m.budget {
                let t = &b.tried[b.chosen];
                eprintln!(
                    "  budget: chose {} {} ({:.2} bytes/probe), the cheapest of {} candidates measured to meet it",
                    t.encoding,
                    t.storage,
                    t.bytes_per_probe,
                    b.tried.len()
                );
                if let Some(pb) = &b.per_brick {
                    eprintln!(
                        "  per brick ({}³): {}; the per-volume choice is written",
                        pb.size,
                        pb.bytes_per_probe.map_or_else(
                            || pb.failed.clone().unwrap_or_default(),
                            |v| format!("{v:.2} bytes/probe, not fewer")
                        )
                    );
                }
            }
            if let Some(b) = &m.bricks {
                eprintln!(
                    "  budget per brick: {} bricks of {}³ probes: {} constant ({} without a valid probe), {} moves of the allocation over bricks; {:.2} bytes/probe{}; chosen encoding and storage per brick:",
                    b.bricks.len(),
                    b.size,
                    b.constant_bricks,
                    b.empty_bricks,
                    b.upgrades,
                    b.bytes_per_probe,
                    b.per_volume_bytes_per_probe
                        .map_or(String::new(), |v| format!(" (one choice for the volume: {v:.2})"))
                );
                for c in &b.choices {
                    eprintln!(
                        "    {:<14} {:<12} {:>6} bricks {:>10} bytes  worst {}",
                        c.encoding,
                        c.storage,
                        c.bricks,
                        c.bytes,
                        b.budget
                            .limits
                            .iter()
                            .zip(&c.worst)
                            .map(|(l, w)| format!("{} {w:.3e}", l.key()))
                            .collect::<Vec<_>>()
                            .join(", ")
                    );
                }
            }
            for (what, s) in [
                ("conversion", &e.conversion),
                ("compression", &e.compression),
                ("total", &e.total),
            ] {
                eprintln!(
                    "  {what:<12} rel-RMSE mean {:.3e} p95 {:.3e} max {:.3e} (probe {})  RMSLE mean {:.3e}  negative {:.2}%",
                    s.rel_rmse.mean, s.rel_rmse.p95, s.rel_rmse.max, s.rel_rmse.worst, s.rmsle.mean, 100.0 * s.negative_fraction.mean
                );
            }
            if let Some(b) = &e.between {
                eprintln!(
                    "  between probes ({} points): compression rel-RMSE mean {:.3e} p95 {:.3e}; total mean {:.3e} p95 {:.3e} max {:.3e}",
                    b.points, b.compression.rel_rmse.mean, b.compression.rel_rmse.p95, b.total.rel_rmse.mean, b.total.rel_rmse.p95, b.total.rel_rmse.max
                );
            }
        }
        Cmd::Validate {
            input,
            manifest,
            from,
            max_rel_rmse,
            max_abs,
            max_negative_fraction,
            per_probe,
            check,
            directions,
            signal,
            json,
            sanitize,
            quiet,
        } => {
            use probepack::metrics::Metric;
            use probepack::validate::{Threshold, Thresholds};
            let t = Thresholds {
                limits: [
                    (Metric::RelRmse, max_rel_rmse),
                    (Metric::MaxAbs, max_abs),
                    (Metric::NegativeFraction, max_negative_fraction),
                ]
                .into_iter()
                .filter_map(|(metric, v)| v.map(|value| Threshold { metric, value }))
                .collect(),
                per_probe,
                signal: parse_signal(signal.as_deref())?,
                checks: match check.as_deref() {
                    Some(c) => probepack::budget::Budget::parse(c)?.limits,
                    None => Vec::new(),
                },
            };
            let from = from
                .as_deref()
                .map(probepack::io::FormatKind::from_name)
                .transpose()?;
            let bar = Bar::new(quiet);
            let v = probepack::validate::validate_with(
                &input,
                from,
                &read_options(sanitize),
                &manifest,
                &t,
                directions,
                &|e| bar.event(e),
            )?;
            bar.event(Event::End);
            if json {
                println!("{}", serde_json::to_string_pretty(&v)?);
            }
            if let Some(d) = v.record.disagreement.as_ref().filter(|_| !v.record.pass) {
                eprintln!(
                    "FAIL record: the files disagree with the manifest's recorded error ({} directions, relative tolerance {:.0e}): {d}",
                    v.record.directions, v.record.tolerance
                );
            } else if !quiet {
                eprintln!(
                    "pass record: the files agree with the manifest's recorded error ({} directions)",
                    v.record.directions
                );
            }
            for c in v.checks.iter().filter(|c| !quiet || !c.pass) {
                eprintln!(
                    "{} {}{} {} = {:.4e} (threshold {:.4e}){}",
                    if c.pass { "pass" } else { "FAIL" },
                    if c.at.is_probes() { "" } else { "between " },
                    c.metric,
                    c.statistic,
                    c.value,
                    c.threshold,
                    if c.failing_count > 0 {
                        format!(
                            ", {} probes over, first {:?}",
                            c.failing_count,
                            &c.failing_probes[..c.failing_probes.len().min(8)]
                        )
                    } else {
                        String::new()
                    }
                );
            }
            if v.checks.is_empty() && !quiet {
                eprintln!(
                    "no thresholds given: total rel-RMSE mean {:.4e}, max {:.4e} ({})",
                    v.error.total.rel_rmse.mean, v.error.total.rel_rmse.max, v.signal
                );
            }
            if !v.pass {
                std::process::exit(1);
            }
        }
        Cmd::Shader {
            encoding,
            texture,
            transfer,
            mono,
            per_brick,
            layout,
            manifest,
            lang,
        } => {
            let req = probepack::shader::ShaderRequest {
                manifest,
                encoding,
                texture,
                transfer,
                mono,
                per_brick,
                layout,
                lang,
            };
            print!("{}", probepack::shader::command_source(&req)?);
        }
        Cmd::Report {
            input,
            output,
            from,
            encodings,
            storages,
            directions,
            profiles,
            signal,
            peers,
            normalised,
            gpu_lookups,
            preview,
            antipodal,
            json,
            sanitize,
            quiet,
        } => {
            use probepack::report::{Input, Normalised, Peer, ReportOptions};
            let mut opts = ReportOptions {
                directions,
                gpu_lookups: gpu_lookups.map_or(DEFAULT_GPU_LOOKUPS, |n| n as usize),
                gpu_software: gpu_lookups.is_some(),
                antipodal,
                preview,
                ..Default::default()
            };
            if !encodings.is_empty() {
                opts.encodings = encodings;
            }
            if !storages.is_empty() {
                opts.storages = storages;
            }
            opts.profiles = profiles
                .iter()
                .map(|p| {
                    p.parse::<probepack::report::Profile>()
                        .context("--profiles")
                })
                .collect::<Result<_>>()?;
            opts.signal = parse_signal(signal.as_deref())?;
            if let Some(v) = layout_list(&peers, "--peers", Peer::from_name)? {
                opts.peers = v;
            }
            if let Some(v) = layout_list(&normalised, "--normalised", Normalised::from_name)? {
                opts.normalised = v;
            }
            let data = Input::read(&input, from.as_deref(), &read_options(sanitize))?;
            report_out(&data, &input, &output, &opts, json, quiet)?;
        }
        Cmd::Check { json, quiet } => {
            let results = probepack::stability::run_battery();
            if json {
                println!("{}", serde_json::to_string_pretty(&results)?);
            } else if quiet {
                let failed: Vec<_> = results.iter().filter(|r| !r.pass).cloned().collect();
                if !failed.is_empty() {
                    print!("{}", probepack::stability::render_text(&failed));
                }
            } else {
                print!("{}", probepack::stability::render_text(&results));
            }
            if results.iter().any(|r| !r.pass) {
                use std::io::Write;
                std::io::stdout().flush()?;
                std::process::exit(1);
            }
        }
        Cmd::Table {
            orders,
            bases,
            cumulative,
            json,
        } => {
            let orders = probepack::table::parse_orders(&orders)?;
            let bases = probepack::table::bases(&bases)?;
            let rows = probepack::table::table(&bases, &orders)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&rows)?);
            } else {
                print!("{}", probepack::table::render_text(&rows, cumulative));
            }
        }
        Cmd::Batch {
            jobs,
            threads,
            no_cache,
            quiet,
        } => run_batch(&jobs, threads, no_cache, quiet)?,
    }
    Ok(())
}

/// `probepack batch`: each job runs as a child process of this executable, one rayon
/// thread per job when several run at once (the bytes do not depend on it).
fn run_batch(
    jobs_file: &std::path::Path,
    threads: Option<usize>,
    no_cache: bool,
    quiet: bool,
) -> Result<()> {
    use probepack::batch::{self, BatchOptions, Outcome};
    if threads == Some(0) {
        anyhow::bail!("--threads: expected at least 1 job at a time, found 0");
    }
    let jobs = batch::load(jobs_file)?;
    let exe = std::env::current_exe().context("locating the probepack executable")?;
    let tool = batch::file_digest(&exe)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = threads.unwrap_or(cores);
    let per_job = (cores / threads.min(jobs.jobs.len()).max(1)).max(1);
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(jobs.jobs.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} jobs {elapsed} {msg}")
                .expect("a valid template"),
        );
        b
    });
    let run_one = |job: &batch::Job| -> std::result::Result<(), String> {
        let out = std::process::Command::new(&exe)
            .args(job.command_line())
            .env("RAYON_NUM_THREADS", per_job.to_string())
            .stdin(std::process::Stdio::null())
            .output()
            .map_err(|e| format!("could not start {}: {e}", exe.display()))?;
        if out.status.success() {
            Ok(())
        } else {
            let err = String::from_utf8_lossy(&out.stderr).trim().to_string();
            Err(match out.status.code() {
                Some(c) => format!("exit {c}: {err}"),
                None => format!("killed by a signal: {err}"),
            })
        }
    };
    let done = |r: &batch::JobResult| {
        if let Some(b) = &bar {
            b.set_message(r.name.clone());
            b.inc(1);
        }
    };
    let opts = BatchOptions {
        threads,
        use_cache: !no_cache,
    };
    let results = batch::run(&jobs, &tool, opts, &run_one, &done);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let width = results
        .iter()
        .map(|r| r.name.len())
        .max()
        .unwrap_or(0)
        .max(3);
    println!("{:width$}  {:>6}  {:>8}", "job", "status", "seconds");
    let mut failed = 0;
    for r in &results {
        let status = match &r.outcome {
            Outcome::Ran => "ran",
            Outcome::Cached => "cached",
            Outcome::Failed(_) => "FAILED",
        };
        println!("{:width$}  {status:>6}  {:>8.3}", r.name, r.seconds);
        if let Outcome::Failed(e) = &r.outcome {
            failed += 1;
            for line in e.lines() {
                println!("{:width$}    {line}", "");
            }
        }
    }
    let cached = results
        .iter()
        .filter(|r| r.outcome == Outcome::Cached)
        .count();
    println!(
        "{} jobs: {} ran, {cached} cached, {failed} failed",
        results.len(),
        results.len() - cached - failed
    );
    if failed > 0 {
        use std::io::Write;
        std::io::stdout().flush()?;
        std::process::exit(1);
    }
    Ok(())
}
