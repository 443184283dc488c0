//! Failure maps of a fracture plane (`granite plot`, `io::failure_map`): one per phase checkpoint, every
//! sub-contact of the fluid-carrying joint drawn once, in the category its state says; the same for a
//! section (`[output] failure_section`).

mod common;

#[test]
fn a_failure_map_per_phase_counts_the_fracture_states_the_summary_counts() {
    let out = common::scratch("failure-map");
    let sets = [
        "model.zone_size=8",
        "model.zone_regions.0.zone_size=2",
        "stages.0.flow_interval=0.02",
        "output.phase_checkpoints=true",
        "output.failure_section={ point = [0, 0, 0], normal = [0, 2, 0], half_width = 0.01 }",
    ];
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_granite"));
    cmd.arg("run").arg(common::scenario_path("pkn.toml")).arg("--out").arg(&out).arg("--quiet");
    for x in sets {
        cmd.arg("--set").arg(x);
    }
    let o = cmd.output().expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary")).expect("json");
    // The model the run's own scenario builds.
    let (sc, src) = granite::scenario::load(&out.join("scenario.toml"), &[]).expect("scenario");
    let sim = granite::run::Simulation::new(sc, &src).expect("builds");
    let figs = granite::io::failure_map::failure_maps(&sim.model, &out).expect("maps");
    let phases = granite::io::failure_map::phase_checkpoints(&out);
    assert_eq!(figs.len(), phases.len());
    assert_eq!(figs.len(), s["stages"].as_array().expect("stages").len(), "one per stage: {phases:?}");
    let frac = sim.model.joint("frac").expect("the fracture");
    let on_frac: usize = (0..sim.model.contacts.a.len())
        .filter(|&c| sim.model.contacts.joint[c] as usize == frac)
        .map(|c| (sim.model.contacts.sub_start[c + 1] - sim.model.contacts.sub_start[c]) as usize)
        .sum();
    let last = figs.last().expect("a map");
    assert_eq!(last.file, format!("failure-{}.png", phases.last().unwrap().file_stem().unwrap().to_str().unwrap()));
    let series = &last.panels[0].series;
    let count = |name: &str| {
        let s = series.iter().find(|x| x.name.starts_with(&format!("{name} ("))).expect(name);
        assert_eq!(s.name, format!("{name} ({})", s.points.len()), "the legend counts its points");
        s.points.len()
    };
    assert_eq!(series.iter().map(|x| x.points.len()).sum::<usize>(), on_frac, "every fracture sub-contact once");
    // The glue joints stay intact, so the fracture's open sub-contacts are all the run's.
    let open = s["failure_now"]["tension_open"].as_u64().expect("count") as usize;
    assert!(open > 0, "the fracture opened");
    assert_eq!(count("open now"), open);
    // PKN's fracture is the vertical plane y = 0: drawn in x and z.
    assert_eq!((last.panels[0].x.as_str(), last.panels[0].y.as_str()), ("x (m)", "z (m)"));
    // `granite plot` writes it.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_granite")).arg("plot").arg(&out).output().expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("plots").join(&last.file).exists());
    // The section y = 0 (the normal of any length): every sub-contact whose gridpoint lies within 1 cm
    // of it, each once, by the state the last phase checkpoint holds.
    let sections =
        granite::io::failure_map::section_maps(&sim.model, &out, [0.0; 3], [0.0, 2.0, 0.0], 0.01).expect("maps");
    assert_eq!(sections.len(), phases.len());
    let section = sections.last().expect("a section");
    assert_eq!(section.file, last.file.replace("failure-", "section-"));
    assert!(out.join("plots").join(&section.file).exists(), "`granite plot` draws the section it is given");
    let slab: Vec<usize> = (0..sim.model.subcontacts.node.len())
        .filter(|&k| sim.model.position(sim.model.subcontacts.node[k])[1].abs() <= 0.01)
        .collect();
    assert!(slab.len() > on_frac, "the fracture's sub-contacts and the glue's at y = 0: {} of {on_frac}", slab.len());
    let series = &section.panels[0].series;
    assert_eq!(series.iter().map(|x| x.points.len()).sum::<usize>(), slab.len());
    let ck = granite::io::checkpoint::read(phases.last().unwrap()).expect("reads");
    let open_in_slab = slab.iter().filter(|&&k| ck.state.sc.state[k].now & 4 != 0).count();
    let drawn = series.iter().find(|x| x.name.starts_with("open now (")).expect("open").points.len();
    assert_eq!(drawn, open_in_slab);
    assert!(open_in_slab > 0);
    // A slab that holds no sub-contact draws nothing.
    let none =
        granite::io::failure_map::section_maps(&sim.model, &out, [0.0, 1e6, 0.0], [0.0, 1.0, 0.0], 0.01).expect("maps");
    assert!(none.is_empty());
}
