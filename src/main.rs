//! The `probepack` command line: a thin layer over the library (ripgrep style: typed
//! errors in the library, `anyhow` only here).

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use probepack::basis::Basis;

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
}

fn parse_orders(s: &str) -> Result<Vec<usize>> {
    let mut v = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        if let Some((a, b)) = part.split_once("..") {
            let a: usize = a
                .trim()
                .parse()
                .with_context(|| format!("--orders: '{part}' is not a range like 2..5"))?;
            let b: usize = b
                .trim()
                .trim_start_matches('=')
                .parse()
                .with_context(|| format!("--orders: '{part}' is not a range like 2..5"))?;
            v.extend(a..=b);
        } else {
            v.push(
                part.parse()
                    .with_context(|| format!("--orders: '{part}' is not an SH order"))?,
            );
        }
    }
    anyhow::ensure!(!v.is_empty(), "--orders: no orders given");
    Ok(v)
}

fn main() {
    if let Err(e) = run() {
        eprintln!("probepack: {e:#}");
        std::process::exit(2);
    }
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Table {
            orders,
            bases,
            cumulative,
            json,
        } => {
            let orders = parse_orders(&orders)?;
            let names: Vec<String> = if bases.is_empty() {
                probepack::basis::TABLE_BASES
                    .iter()
                    .map(|s| s.to_string())
                    .collect()
            } else {
                bases
            };
            let bases = names
                .iter()
                .map(|n| Basis::from_name(n))
                .collect::<Result<Vec<_>, _>>()?;
            let rows = probepack::table::table(&bases, &orders)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&rows)?);
            } else {
                print!("{}", probepack::table::render_text(&rows, cumulative));
            }
        }
    }
    Ok(())
}
