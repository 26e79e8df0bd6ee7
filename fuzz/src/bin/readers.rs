//! AFL target over every reader (`cargo afl build --release`, then
//! `cargo afl fuzz -i corpus/readers -o findings target/release/readers`).
//!
//! With `PROBEPACK_FUZZ_READER=NAME` (a name from `dispatch::name`) every input goes to
//! that reader and its selector byte is ignored: one campaign per reader, counted
//! separately (`campaign.sh`). `PROBEPACK_FUZZ_LIST=1` prints the reader names and
//! `PROBEPACK_FUZZ_SELECTOR_OF=FILE` the reader a corpus file's first byte picks.

#[path = "../dispatch.rs"]
mod dispatch;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

/// The allocation cap: more than 256 MB live at once is a finding. Over it an
/// allocation returns null, so Rust aborts (`handle_alloc_error`) and AFL records a
/// crash. (afl-fuzz's own `-m` limits address space, which the instrumented binary
/// exceeds before it runs an input.)
const CAP: usize = 256 << 20;
static LIVE: AtomicUsize = AtomicUsize::new(0);
struct Capped;

unsafe impl GlobalAlloc for Capped {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if LIVE.fetch_add(l.size(), Relaxed) + l.size() > CAP {
            LIVE.fetch_sub(l.size(), Relaxed);
            return std::ptr::null_mut();
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        LIVE.fetch_sub(l.size(), Relaxed);
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        if new > l.size() && LIVE.fetch_add(new - l.size(), Relaxed) + new - l.size() > CAP {
            LIVE.fetch_sub(new - l.size(), Relaxed);
            return std::ptr::null_mut();
        }
        let q = unsafe { System.realloc(p, l, new) };
        if q.is_null() && new > l.size() {
            LIVE.fetch_sub(new - l.size(), Relaxed);
        } else if !q.is_null() && new < l.size() {
            LIVE.fetch_sub(l.size() - new, Relaxed);
        }
        q
    }
}

#[global_allocator]
static ALLOC: Capped = Capped;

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
