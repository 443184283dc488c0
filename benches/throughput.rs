//! `cargo bench`: mechanical step throughput on the generated ≥ 200k-zone assembly (see `granite::bench`).
//! Prints one JSON object per configuration. `GRANITE_BENCH_ZONES` and `GRANITE_BENCH_STEPS` resize it.

fn main() {
    let zones = std::env::var("GRANITE_BENCH_ZONES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200_000);
    let steps = std::env::var("GRANITE_BENCH_STEPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200);
    match granite::bench::run(zones, steps, 1) {
        Ok(r) => println!("{}", serde_json::to_string(&r).unwrap_or_default()),
        Err(e) => {
            eprintln!("bench failed: {e}");
            std::process::exit(1);
        }
    }
}
