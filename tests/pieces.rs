//! The mechanical step's pieces (`Subdomain::pieces`): a block chunk cut into pieces whose gridpoints are
//! gathered and moved as soon as their zones are done. Any piece size must give the same bits — the
//! order of a gridpoint's sum is its gather list's, and no zone may read a velocity already moved — and
//! the cut must keep its promise: every owned zone of a piece's block that acts on one of the piece's
//! gridpoints lies in that piece or an earlier one.

/// One jointless cube of about 6 000 zones (one block: the multi-piece path only shows on blocks larger
/// than a piece), on one subdomain.
fn cube() -> (granite::run::Simulation, granite::domain::Subdomain) {
    let text = granite::bench::single_block_text(6000, 10);
    let (sc, src) = granite::scenario::load_str("pieces", &text, &[]).expect("loads");
    let mut sim = granite::run::Simulation::new(sc, &src).expect("builds");
    let (_, mut subs) = sim.decompose(1).expect("one subdomain");
    let sub = subs.remove(0);
    (sim, sub)
}

/// The cube's top (at height `top`) pressed down and its base held, as the scenario's stage would hold
/// them, on the gridpoints `sub` owns.
fn press(sub: &mut granite::domain::Subdomain, top: f64) {
    for k in 0..sub.gp.n_owned {
        if sub.gp.x[k].z < 1e-9 {
            sub.gp.fix[k] = 0b111;
        } else if sub.gp.x[k].z > top - 1e-9 {
            sub.gp.fix[k] = 0b100;
            sub.gp.vfix[k].z = -1e-3;
        }
    }
}

#[test]
fn every_piece_holds_the_zones_its_gridpoints_need() {
    let (_, mut sub) = cube();
    for size in [1, 7, 64, 500, 2048, usize::MAX] {
        sub.cut_pieces(size);
        let n_owned = sub.zones.n_owned;
        let mut next_zone = 0;
        let mut next_gp = 0;
        let mut pieces = 0;
        for (chunk, zones, gps) in &sub.pieces {
            assert!(*chunk <= zones.start, "size {size}: a piece before its chunk");
            // Pieces follow one another without gaps over the owned zones and gridpoints.
            assert_eq!(zones.start, next_zone, "size {size}");
            assert_eq!(gps.start, next_gp, "size {size}");
            (next_zone, next_gp) = (zones.end, gps.end);
            for g in gps.clone() {
                let list = &sub.gp.zone_csr[sub.gp.zone_start[g] as usize..sub.gp.zone_start[g + 1] as usize];
                for &e in list {
                    let k = (e / 4) as usize;
                    assert!(k >= n_owned || k < zones.end, "size {size}: gridpoint {g} needs zone {k} after its piece");
                }
            }
            pieces += 1;
        }
        assert_eq!((next_zone, next_gp), (n_owned, sub.gp.n_owned), "size {size}: the pieces cover the owned work");
        if size == 64 {
            assert!(pieces > 50, "a 6 000-zone block in pieces of 64 zones: {pieces} pieces");
        }
        if size == usize::MAX {
            assert_eq!(pieces, sub.chunks.len(), "one piece a chunk");
        }
    }
}

#[test]
fn any_piece_size_gives_the_same_bits() {
    let bits = |size: usize| -> Vec<u64> {
        let (_, mut sub) = cube();
        sub.cut_pieces(size);
        let top = sub.gp.x.iter().map(|p| p.z).fold(f64::MIN, f64::max);
        press(&mut sub, top);
        let mut t = granite::domain::Serial;
        for n in 0..200 {
            granite::physics::step(&mut sub, &mut t, n % 10 == 0);
        }
        let mut out: Vec<u64> =
            sub.gp.x.iter().chain(&sub.gp.v).flat_map(|p| [p.x, p.y, p.z]).map(f64::to_bits).collect();
        out.extend(sub.zones.stress.iter().flatten().map(|s| s.to_bits()));
        out
    };
    let whole = bits(usize::MAX);
    for size in [1, 37, 2048] {
        assert!(bits(size) == whole, "pieces of {size} zones changed the bits of 200 steps");
    }
}

/// The conduction steps stage their zones' heat flows in the same ring as the forces, piece by piece:
/// explicit, implicit and RKL2 steps of a temperature field must give the same bits for any piece size.
#[test]
fn any_piece_size_gives_the_same_conduction_bits() {
    for scheme in ["explicit", "implicit", "rkl2"] {
        let bits = |size: usize| -> Vec<u64> {
            let text = granite::bench::single_block_text(6000, 10)
                + "[thermal]\ninitial_temperature = 300\n[[stages]]\nname = \"heat\"\nkind = \"thermal\"\nsteps = 1\n\
                   apply = [{ group = \"bottom\", kind = \"temperature\", value = 350 }]\n";
            let sets = [
                format!("thermal.scheme={scheme}"),
                "rock.conductivity=3".to_string(),
                "rock.heat_capacity=800".to_string(),
            ];
            let (sc, src) = granite::scenario::load_str("pieces", &text, &sets).expect("loads");
            let mut sim = granite::run::Simulation::new(sc, &src).expect("builds");
            let (_, mut subs) = sim.decompose(1).expect("one subdomain");
            let mut sub = subs.remove(0);
            sub.cut_pieces(size);
            let mut t = granite::domain::Serial;
            let dt = granite::physics::heat::stage_thermal_step(&mut sub, &mut t).expect("a stable step");
            sub.settings.dt_th = if scheme == "explicit" { dt } else { 6.0 * dt };
            for (k, x) in sub.gp.x.clone().iter().enumerate() {
                sub.gp.temp[k] = 300.0 + 40.0 * x.z + 3.0 * x.x * x.y;
            }
            for n in 0..30 {
                let (_, flow) = granite::physics::thermal_step(&mut sub, &mut t, n % 5 == 0);
                flow.expect("no flow network to fail");
            }
            sub.gp.temp.iter().map(|t| t.to_bits()).collect()
        };
        let whole = bits(usize::MAX);
        let first = f64::from_bits(whole[0]);
        assert!(whole.iter().any(|&b| f64::from_bits(b) != first), "{scheme}: a temperature field");
        for size in [1, 37, 2048] {
            assert!(bits(size) == whole, "{scheme}: pieces of {size} zones changed the bits of 30 steps");
        }
    }
}

/// With the ghost zones' forces received (`mechanics.ghost_zones = "receive"`, `domain::forces`) each
/// piece copies out of the ring the forces that must outlive it, and the late gridpoints move after the
/// round: on 3 subdomains any piece size must give the bits of one subdomain.
#[test]
fn any_piece_size_gives_the_same_bits_with_received_ghost_forces() {
    let bits = |parts: usize, size: usize| -> Vec<u64> {
        let text = granite::bench::single_block_text(6000, 10);
        let sets = ["mechanics.ghost_zones=receive".to_string()];
        let (sc, src) = granite::scenario::load_str("pieces", &text, &sets).expect("loads");
        let mut sim = granite::run::Simulation::new(sc, &src).expect("builds");
        let (dec, mut subs) = sim.decompose(parts).expect("splits");
        let top = sim.model.positions().iter().map(|p| p.z).fold(f64::MIN, f64::max);
        for sub in &mut subs {
            assert_eq!(sub.round.is_some(), parts > 1, "the round where there are ghost zones");
            sub.cut_pieces(size);
            press(sub, top);
        }
        let outcomes = granite::domain::run_subdomains(&dec, subs, None::<()>, None, |sub, t, _| {
            for n in 0..200 {
                granite::physics::step(sub, t, n % 10 == 0);
            }
            Ok(())
        });
        let (mut gps, mut zones) = (Vec::new(), Vec::new());
        for o in outcomes {
            let (sub, ()) = o.expect("steps");
            for k in 0..sub.gp.n_owned {
                let (x, v) = (sub.gp.x[k], sub.gp.v[k]);
                gps.push((sub.gp.global[k], [x.x, x.y, x.z, v.x, v.y, v.z].map(f64::to_bits)));
            }
            for k in 0..sub.zones.n_owned {
                zones.push((sub.zones.global[k], sub.zones.stress[k].map(f64::to_bits)));
            }
        }
        gps.sort_unstable();
        zones.sort_unstable();
        gps.iter().flat_map(|g| g.1).chain(zones.iter().flat_map(|z| z.1)).collect()
    };
    let whole = bits(1, usize::MAX);
    for size in [1, 37, 2048, usize::MAX] {
        assert!(bits(3, size) == whole, "3 subdomains, pieces of {size} zones: not one subdomain's bits");
    }
}
