//! AFL target over every reader (`cargo afl build --release`, then
//! `cargo afl fuzz -i corpus/readers -o findings target/release/readers`).

#[path = "../dispatch.rs"]
mod dispatch;

fn main() {
    afl::fuzz!(|data: &[u8]| {
        dispatch::one(data);
    });
}
