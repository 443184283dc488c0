//! The reservoir-scale FTES model (issue 32), coarse: `scenarios/reservoir_ftes.toml` zoned 12 m / 4 m
//! (5 040 zones), its seasons shortened. The stimulation breaks every disc open, its balances close, the heat the injector put in is the
//! injected water's above the reservoir temperature (computed here), the wells' water is shared among
//! the five fractures by the network and none is lost on the way, the run is bitwise on 1, 2 and 3
//! subdomains, and a restart from inside a season gives the same bits and the same seasons.

mod common;
use granite::io::checkpoint;
use granite::run::{CheckpointPolicy, RunOptions, Simulation};
use granite::scenario;

/// The coarse variant, the shipped stimulation at flow intervals of 50 ms (600 steps each), then
/// charge and discharge 20 days each with 5-day rests, once.
const SETS: [&str; 9] = [
    "model.zone_size=12",
    "model.zone_regions.0.zone_size=4",
    "stages.1.flow_interval=0.05",
    "stages.2.flow_interval=0.05",
    "stages.3.duration=1728000",
    "stages.4.duration=432000",
    "stages.5.duration=1728000",
    "stages.6.duration=432000",
    "cycles.0.repeat=1",
];

/// The water the stimulation injects (m³): 10 l/s for 30 s.
const STIMULATION: f64 = 0.01 * 30.0;

fn sim(sets: &[&str]) -> Simulation {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let (sc, src) = scenario::load(&common::scenario_path("reservoir_ftes.toml"), &sets).expect("loads");
    Simulation::new(sc, &src).expect("builds")
}

/// A checkpoint every 1211 steps (kept): the charge begins at step 1210 (10 confining steps, then
/// 600 and 600 of the stimulation and the bleed-off), so the first lies one step into it.
fn every_step(threads: usize) -> RunOptions {
    let checkpoints = CheckpointPolicy { keep: 100, every_steps: Some(1211), ..Default::default() };
    RunOptions { threads, checkpoints, ..RunOptions::threads(threads) }
}

#[test]
fn two_short_seasons_balance_share_the_wells_and_restart_bitwise() {
    let first = common::scratch("reservoir-first");
    let s = sim(&SETS).run_with(&first, &every_step(2)).expect("runs");
    assert_eq!(s.counts.zones, 5040);
    let names: Vec<&str> = s.seasons.iter().map(|x| x.name.as_str()).collect();
    assert_eq!(names, ["charge (cycle 1)", "rest1 (cycle 1)", "discharge (cycle 1)", "rest2 (cycle 1)"]);
    let f = s.flow.as_ref().expect("flow");
    let h = s.heat.as_ref().expect("heat");
    assert!(f.balance.abs() <= 1e-10, "fluid balance {}", f.balance);
    assert!(h.rock_balance.abs() <= 1e-10 && h.fluid_balance.abs() <= 1e-10, "{h:?}");
    // 0.5 l/s for 20 days at 90 °C over the reservoir's 25 °C, ρ_f c_f = 1000 × 4180 J/(m³ K).
    let charge = &s.seasons[0];
    let volume = 5e-4 * 1728000.0;
    let heat = 1000.0 * 4180.0 * (363.15 - 298.15) * volume;
    assert!((charge.fluid_injected - volume).abs() < 1e-9 * volume, "{charge:?}");
    assert!((charge.heat_injected - heat).abs() < 1e-9 * heat, "{} J against {heat} J", charge.heat_injected);
    assert!(charge.heat_recovered > 0.0 && charge.heat_recovered < charge.heat_injected, "{charge:?}");
    let discharge = &s.seasons[2];
    assert!(discharge.heat_injected.abs() < 1e-6 * heat, "water at T0 brings no heat: {discharge:?}");
    assert!(discharge.heat_recovered > 0.0, "{discharge:?}");
    let rf = s.seasons[3].recovery_factor.expect("a recovery factor");
    assert!(rf > 0.0 && rf < 1.0, "recovery factor {rf}");
    assert!((s.seasons[3].heat_stored - (heat - charge.heat_recovered - discharge.heat_recovered)).abs() < 1e-6 * heat);
    // The stimulation created the discs: every sub-contact of each broke open in tension, and each
    // is broken over its whole area. The wells gave the discs at least what was injected (a shut-in
    // well also passes water from one disc to another, counted both ways).
    assert_eq!(s.fractures.len(), 5);
    let injected = 2.0 * volume + STIMULATION;
    let given: f64 = s.fractures.iter().map(|x| x.well_inflow).sum();
    let taken: f64 = s.fractures.iter().map(|x| x.well_outflow).sum();
    assert!(given >= injected - 1e-5 * volume && taken >= f.outflow - 1e-5 * volume, "{given} {taken}");
    let shares: f64 = s.fractures.iter().map(|x| x.flow_share).sum();
    assert!((shares - 1.0).abs() < 1e-12, "shares sum to {shares}");
    for x in &s.fractures {
        assert!(x.disc_area > 0.9 * std::f64::consts::PI * 64.0 && x.wet_area > 0.0, "{x:?}");
        assert!((x.broken_area - x.disc_area).abs() < 1e-9 * x.disc_area, "{}: broken {x:?}", x.name);
        let (now, past) = (x.failed_now["tension_open"], x.failed_past["tension_open"]);
        assert!(past > 0 && now == 0, "{}: open in tension {now} now, {past} ever", x.name);
        assert!((x.flow_share - 0.2).abs() < 0.02, "{}: share {}", x.name, x.flow_share);
    }
    for threads in [1usize, 3] {
        let d = common::scratch(&format!("reservoir-{threads}"));
        let o = sim(&SETS).run_with(&d, &RunOptions::threads(threads)).expect("runs");
        assert_eq!(o.state_hash, s.state_hash, "{threads} subdomains");
    }
    // A checkpoint inside the charge (entry 3, past its first step), restarted on 1 and 3 threads.
    let inside = checkpoint::list(&first.join("checkpoints"))
        .expect("list")
        .into_iter()
        .find(|p| checkpoint::read(p).is_ok_and(|c| c.stage == 3 && c.stage_step > 0))
        .expect("a checkpoint inside the charge");
    let seasons = serde_json::to_string(&s.seasons).expect("json");
    for threads in [1usize, 3] {
        let d = common::scratch(&format!("reservoir-restart-{threads}"));
        std::fs::copy(first.join("history.csv"), d.join("history.csv")).expect("copy");
        let o = RunOptions { restart: Some(inside.clone()), ..RunOptions::threads(threads) };
        let r = sim(&SETS).run_with(&d, &o).expect("restart");
        assert_eq!(r.state_hash, s.state_hash, "restart inside the charge on {threads} threads");
        assert_eq!(serde_json::to_string(&r.seasons).expect("json"), seasons);
    }
}

/// The network shares a well's water by what each fracture conducts. Without the stimulation (whose
/// end discs, less shadowed by the others, open wider), five identical discs each take a fifth of
/// it, to 1e-9, and the wells' water is all accounted for; one disc made larger (10 m against 8 m) takes more than a fifth, the others less, and
/// the shares sum to 1.
#[test]
fn a_larger_disc_takes_more_of_the_wells_water() {
    let mut sets = SETS.to_vec();
    sets.extend(["stages.1.apply.0.value=0", "stages.4.duration=86400", "stages.5.duration=86400"]);
    let d = common::scratch("reservoir-equal");
    let s = sim(&sets).run_with(&d, &RunOptions::threads(2)).expect("runs");
    for x in &s.fractures {
        assert!((x.flow_share - 0.2).abs() < 1e-9, "{}: share {}", x.name, x.flow_share);
    }
    // What the wells gave the discs is what was injected (the charge's 20 days and the discharge's
    // one), and what they took is what was produced, less the wells' own compression (m³ to 1e-6).
    let volume = 5e-4 * (1728000.0 + 86400.0);
    let outflow = s.flow.as_ref().expect("flow").outflow;
    let given: f64 = s.fractures.iter().map(|x| x.well_inflow).sum();
    let taken: f64 = s.fractures.iter().map(|x| x.well_outflow).sum();
    assert!((given - volume).abs() < 1e-6 * volume, "wells gave {given} m³ of {volume} injected");
    assert!((taken - outflow).abs() < 1e-6 * volume, "producers took {taken} m³, {outflow} left");
    sets.push("model.cuts.2.disc.radius=10");
    let d = common::scratch("reservoir-unequal");
    let s = sim(&sets).run_with(&d, &RunOptions::threads(2)).expect("runs");
    let shares: Vec<f64> = s.fractures.iter().map(|x| x.flow_share).collect();
    assert!((shares.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{shares:?}");
    assert!(shares[2] > 0.2 && shares.iter().enumerate().all(|(k, &x)| k == 2 || x < shares[2]), "{shares:?}");
}

/// What a reservoir scenario can get wrong is named at its key, with the file's line: a well that
/// crosses no fracture, a disc of no size or of an unknown joint, a well with both ends at one point,
/// a thermal step in seconds for a scheme that has none.
#[test]
fn wells_discs_and_steps_refuse_what_they_cannot_mean() {
    let error = |extra: &[&str]| {
        let mut sets: Vec<String> = SETS.iter().map(|s| s.to_string()).collect();
        sets.extend(extra.iter().map(|s| s.to_string()));
        match scenario::load(&common::scenario_path("reservoir_ftes.toml"), &sets) {
            Err(e) => e.to_string(),
            Ok((sc, src)) => Simulation::new(sc, &src).err().map(|e| e.to_string()).unwrap_or_default(),
        }
    };
    for (sets, want) in [
        (&["groups.6.well.from=[0, -25, -500]", "groups.6.well.to=[60, -25, -500]"][..], "crosses no joint"),
        (&["model.cuts.0.disc.radius=0"][..], "radius"),
        (&["model.cuts.0.disc.joint=\"nothing\""][..], "no joint named"),
        (&["groups.7.well.to=[0, 5, -500]"][..], "`to` != `from`"),
        (&["thermal.scheme=\"rkl2\""][..], "a step in seconds is for scheme"),
    ] {
        let e = error(sets);
        assert!(e.contains(want), "{sets:?}: want '{want}' in: {e}");
        assert!(e.contains("reservoir_ftes.toml") || e.contains("--set"), "{sets:?}: located: {e}");
    }
}
