//! `cargo bench`: mechanical step throughput on the generated ≥ 200k-zone assembly (see `granite::bench`).
//! Prints one JSON object. `GRANITE_BENCH_ZONES`, `GRANITE_BENCH_STEPS` and `GRANITE_BENCH_THREADS`
//! resize it.

fn main() {
    let zones = std::env::var("GRANITE_BENCH_ZONES").ok().and_then(|v| v.parse().ok()).unwrap_or(200_000);
    let steps = std::env::var("GRANITE_BENCH_STEPS").ok().and_then(|v| v.parse().ok()).unwrap_or(200);
    let threads = std::env::var("GRANITE_BENCH_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(1);
    match granite::bench::run(zones, steps, threads) {
        Ok(r) => println!("{}", serde_json::to_string(&r).unwrap_or_default()),
        Err(e) => {
            eprintln!("bench failed: {e}");
            std::process::exit(1);
        }
    }
}
