//! AFL target over every reader (`cargo afl build --release`, then
//! `cargo afl fuzz -i corpus/readers -o findings target/release/readers`).
//!
//! With `PROBEPACK_FUZZ_READER=NAME` (a name from `dispatch::name`) every input goes to
//! that reader and its selector byte is ignored: one campaign per reader, counted
//! separately (`campaign.sh`). `PROBEPACK_FUZZ_LIST=1` prints the reader names and
//! `PROBEPACK_FUZZ_SELECTOR_OF=FILE` the reader a corpus file's first byte picks.

#[path = "../dispatch.rs"]
mod dispatch;

fn main() {
    if std::env::var_os("PROBEPACK_FUZZ_LIST").is_some() {
        (0..dispatch::TARGETS).for_each(|s| println!("{}", dispatch::name(s)));
        return;
    }
    if let Some(f) = std::env::var_os("PROBEPACK_FUZZ_SELECTOR_OF") {
        let b = std::fs::read(&f).unwrap_or_default();
        if let Some(&s) = b.first() {
            println!("{}", dispatch::name(s as usize % dispatch::TARGETS));
        }
        return;
    }
    let fixed = std::env::var("PROBEPACK_FUZZ_READER").ok().map(|n| {
        dispatch::selector(&n).unwrap_or_else(|| {
            let names: Vec<_> = (0..dispatch::TARGETS).map(dispatch::name).collect();
            panic!(
                "PROBEPACK_FUZZ_READER={n}: expected one of {}",
                names.join(", ")
            )
        })
    });
    afl::fuzz!(|data: &[u8]| {
        match (fixed, data.split_first()) {
            (Some(sel), Some((_, rest))) => dispatch::run(sel, rest),
            (None, _) => dispatch::one(data),
            _ => {}
        }
    });
}
