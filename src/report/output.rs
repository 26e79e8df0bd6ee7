//! Report outputs: JSON, CSV, Markdown, SVG plot (plotters), PNG heat maps.

use super::Report;
use crate::error::{Error, Result};
use crate::fsio::write_atomic;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Writes every output into `dir` (created if missing); returns the files written.
pub fn write_outputs(dir: &Path, r: &Report) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut files = Vec::new();
    let json = serde_json::to_vec_pretty(r)
        .map_err(|e| Error::Numeric(format!("report serialisation: {e}")))?;
    let p = dir.join("report.json");
    write_atomic(&p, &json)?;
    files.push(p);
    let p = dir.join("report.csv");
    write_atomic(&p, csv(r).as_bytes())?;
    files.push(p);
    let p = dir.join("report.md");
    write_atomic(&p, markdown(r).as_bytes())?;
    files.push(p);
    let p = dir.join("pareto.svg");
    write_atomic(&p, svg(r)?.as_bytes())?;
    files.push(p);
    for h in &r.heat {
        let (w, hh) = h.size;
        let max = h
            .reference
            .iter()
            .flat_map(|v| v.iter())
            .fold(0.0f32, |m, &x| m.max(x.abs()));
        // Exposure so the brightest reference texel maps to ~1.
        let exposure = if max > 0.0 { -max.log2() } else { 0.0 };
        let stem = format!("{}_probe{}", h.encoding, h.probe);
        let pr = dir.join(format!("{stem}_reference.png"));
        crate::envmap::write_latlong_png(&pr, w, hh, &h.reference, exposure)?;
        let pc = dir.join(format!("{stem}_reconstruction.png"));
        crate::envmap::write_latlong_png(&pc, w, hh, &h.reconstruction, exposure)?;
        let err: Vec<f32> = h
            .reference
            .iter()
            .zip(&h.reconstruction)
            .map(|(a, b)| ((0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f32>() / 3.0).sqrt())
            .collect();
        let emax = err.iter().fold(0.0f32, |m, &x| m.max(x));
        let pe = dir.join(format!("{stem}_error.png"));
        crate::envmap::write_heatmap_png(&pe, w, hh, &err, emax)?;
        files.extend([pr, pc, pe]);
    }
    for (stem, p) in &r.previews {
        files.extend(crate::gpu::preview::write(
            dir,
            &format!("preview_{stem}"),
            p,
        )?);
    }
    Ok(files)
}

fn csv(r: &Report) -> String {
    let mut s = String::from(
        "encoding,storage,profile,signal,bytes_per_probe,fetches_per_lookup,textures,lookup_ns,convert_ms,compress_ms,conversion_rel_rmse_mean,conversion_rel_rmse_p95,compression_rel_rmse_mean,total_rel_rmse_mean,total_rel_rmse_p95,total_rel_rmse_max,total_worst_probe,total_rmse_mean,total_max_abs_max,total_smape_mean,total_rmsle_mean,total_negative_fraction_mean,between_points,between_conversion_rel_rmse_mean,between_compression_rel_rmse_mean,between_total_rel_rmse_mean,between_total_rel_rmse_p95,between_total_rel_rmse_max,pareto_lookup,pareto_bytes,gpu_ns,gpu_texture_fetches,gpu_alu_ops\n",
    );
    for c in &r.candidates {
        // Between probes: empty cells where it is not measured (no grid).
        let between = match &c.between {
            Some(b) => format!(
                "{},{:e},{:e},{:e},{:e},{:e}",
                b.points,
                b.conversion.rel_rmse.mean,
                b.compression.rel_rmse.mean,
                b.total.rel_rmse.mean,
                b.total.rel_rmse.p95,
                b.total.rel_rmse.max
            ),
            None => ",,,,,".into(),
        };
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{:.3},{:.3},{:.3},{:e},{:e},{:e},{:e},{:e},{:e},{},{:e},{:e},{:e},{:e},{:e},{},{},{},{},{},{}",
            c.encoding,
            c.storage,
            c.profile.as_deref().unwrap_or(""),
            c.signal,
            c.bytes_per_probe,
            c.fetches_per_lookup,
            c.textures,
            c.lookup_ns,
            c.convert_ms,
            c.compress_ms,
            c.conversion.rel_rmse.mean,
            c.conversion.rel_rmse.p95,
            c.compression.rel_rmse.mean,
            c.total.rel_rmse.mean,
            c.total.rel_rmse.p95,
            c.total.rel_rmse.max,
            c.total.rel_rmse.worst,
            c.total.rmse.mean,
            c.total.max_abs.max,
            c.total.smape.mean,
            c.total.rmsle.mean,
            c.total.negative_fraction.mean,
            between,
            c.pareto_lookup,
            c.pareto_bytes,
            c.gpu.ns.map_or("n/a".into(), |v| format!("{v:.3}")),
            c.gpu.texture_fetches.map_or("n/a".into(), |v| v.to_string()),
            c.gpu.alu_ops.map_or("n/a".into(), |v| v.to_string())
        );
    }
    s
}

fn markdown(r: &Report) -> String {
    let mut s = format!(
        "# probepack report: {}\n\n{} input, {} probes measured over {} directions each; {:.1} s.\n\n| {} |\n|{}\n",
        r.input,
        r.input_kind,
        r.probes,
        r.directions,
        r.seconds,
        super::COLUMNS.map(|c| c.0).join(" | "),
        "---|".repeat(super::COLUMNS.len())
    );
    for c in &r.candidates {
        let cells: Vec<String> = super::COLUMNS.iter().map(|col| (col.2)(c)).collect();
        let _ = writeln!(s, "| {} |", cells.join(" | "));
    }
    s.push_str(
        "\nconv / comp / total rel: relative RMSE (solid-angle weighted RMSE over the mean reference, `src/metrics.rs`) of the conversion, the compression and both, mean over probes; p95 and max @probe: of the total, over probes; betw rel: the total between probes (inside the cells, fetches emulated), mean over sample points (`formats/between.md`). ",
    );
    s.push_str("front: on the Pareto front of total rel-RMSE against lookup cost (L) or bytes per probe (B). ");
    let _ = write!(
        s,
        "GPU ns: one compute pass of the shipped shader per lookup on {}. ",
        r.gpu_adapter
    );
    s.push_str("Lookup ns are measured on this machine, one thread, f32.\n\n![error against lookup cost](pareto.svg)\n\n");
    for h in &r.heat {
        let stem = format!("{}_probe{}", h.encoding, h.probe);
        let _ = writeln!(s, "{} worst probe {}: ![reference]({stem}_reference.png) ![reconstruction]({stem}_reconstruction.png) ![error]({stem}_error.png)\n", h.encoding, h.probe);
    }
    s
}

fn svg(r: &Report) -> Result<String> {
    use plotters::prelude::*;
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (800, 520)).into_drawing_area();
        let plot_err = |e: String| Error::Numeric(format!("plot: {e}"));
        root.fill(&WHITE).map_err(|e| plot_err(e.to_string()))?;
        let pts: Vec<(f64, f64)> = r
            .candidates
            .iter()
            .map(|c| (c.lookup_ns.max(1e-3), c.total.rel_rmse.mean.max(1e-9)))
            .collect();
        let (xmin, xmax) = pts
            .iter()
            .fold((f64::MAX, 0.0f64), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (ymin, ymax) = pts
            .iter()
            .fold((f64::MAX, 0.0f64), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let mut chart = ChartBuilder::on(&root)
            .margin(20)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .caption(
                format!("{}: error against lookup cost", r.input),
                ("sans-serif", 18),
            )
            .build_cartesian_2d(
                (xmin * 0.8..xmax * 1.25).log_scale(),
                (ymin * 0.5..ymax * 2.0).log_scale(),
            )
            .map_err(|e| plot_err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("CPU ns per lookup")
            .y_desc("total rel-RMSE (mean)")
            .draw()
            .map_err(|e| plot_err(e.to_string()))?;
        chart
            .draw_series(pts.iter().zip(&r.candidates).map(|(&p, c)| {
                let col = if c.pareto_lookup { RED } else { BLUE };
                Circle::new(p, 4, col.filled())
            }))
            .map_err(|e| plot_err(e.to_string()))?;
        chart
            .draw_series(
                pts.iter()
                    .zip(&r.candidates)
                    .filter(|(_, c)| c.pareto_lookup)
                    .map(|(&p, c)| {
                        Text::new(
                            format!("{} {}", c.encoding, c.storage),
                            p,
                            ("sans-serif", 11),
                        )
                    }),
            )
            .map_err(|e| plot_err(e.to_string()))?;
        let mut front: Vec<(f64, f64)> = pts
            .iter()
            .zip(&r.candidates)
            .filter(|(_, c)| c.pareto_lookup)
            .map(|(p, _)| *p)
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(front, RED.stroke_width(2)))
            .map_err(|e| plot_err(e.to_string()))?;
        root.present().map_err(|e| plot_err(e.to_string()))?;
    }
    Ok(buf)
}
