//! The ball-handling task in one process, no DDS: the ball task core, the control stack
//! (both arms' impedance and SAC, the bridge) and the plant core, at the shipped parameters
//! (`pneumarm_stack::ball_run`). The separate-process run over DDS
//! (launch_scripts/ball_handling.sh) computes the same thing; this is its fast, in-process
//! twin, run here over 20 sensor-noise seeds, since a result that holds for one seed only is
//! luck.

use pneumarm_plant::PlantParams;
use pneumarm_stack::ball_run::{self, criteria, BallRunResult};
use pneumarm_stack::StackParams;
use pneumarm_task::TaskParams;

/// The seals' friction of the plant scaled for a perturbed run: (Coulomb, breakaway) in Pa
/// on every joint. The shipped values are (20 kPa, 30 kPa), from the catalogues; the low end
/// is a low-friction seal (breakaway 0.02 MPa), the high end a standard seal's 0.045 MPa.
fn with_seals(mut pp: PlantParams, coulomb_pa: f64, breakaway_pa: f64) -> PlantParams {
    let a = &mut pp.actuators;
    for s in [&mut a.s1, &mut a.s2, &mut a.s3, &mut a.s4] {
        s.seal_coulomb_pa = coulomb_pa;
        s.seal_breakaway_pa = breakaway_pa;
    }
    pp
}

fn runs(seeds: std::ops::Range<u64>, plant: &PlantParams) -> Vec<(u64, BallRunResult)> {
    runs_with_delay(seeds, plant, 0.0)
}

/// Prints each run's summary; asserts that every run met every criterion.
fn assert_every_criterion(results: &[(u64, BallRunResult)]) {
    for (seed, r) in results {
        println!("seed {seed}: {}", r.summary_line());
    }
    let failed: Vec<String> = results
        .iter()
        .filter(|(_, r)| !r.failures().is_empty())
        .map(|(seed, r)| format!("seed {seed}: {:?}", r.failures()))
        .collect();
    assert!(failed.is_empty(), "{failed:#?}");
}

/// Runs over `seeds`, each with a loop delay drawn per period from 0 to `max_delay_s` (seeded
/// by the noise seed).
fn runs_with_delay(
    seeds: std::ops::Range<u64>,
    plant: &PlantParams,
    max_delay_s: f64,
) -> Vec<(u64, BallRunResult)> {
    runs_over_link(seeds, plant, max_delay_s, None)
}

/// [`runs_with_delay`] over a lossy link (`ball_run::Link`, seeded by the noise seed too):
/// `link` = (loss, outage s, whether the controllers wait for the bridge).
fn runs_over_link(
    seeds: std::ops::Range<u64>,
    plant: &PlantParams,
    max_delay_s: f64,
    link: Option<(f64, f64, bool)>,
) -> Vec<(u64, BallRunResult)> {
    let seeds: Vec<u64> = seeds.collect();
    let mut out: Vec<(u64, BallRunResult)> = std::thread::scope(|s| {
        let handles: Vec<_> = seeds
            .chunks(seeds.len().div_ceil(2))
            .map(|chunk| {
                s.spawn(move || {
                    chunk
                        .iter()
                        .map(|&seed| {
                            let mut pp = plant.clone();
                            pp.sensor.noise_seed = seed;
                            let (sp, tp) = (StackParams::shipped(), TaskParams::shipped());
                            let link = link.map_or(
                                ball_run::Link::NONE,
                                |(loss, outage_s, wait_for_bridge)| ball_run::Link {
                                    loss,
                                    outage_s,
                                    seed,
                                    wait_for_bridge,
                                },
                            );
                            (
                                seed,
                                ball_run::run_with_link(
                                    &pp,
                                    &sp,
                                    &tp,
                                    &ball_run::LoopDelay {
                                        min_s: 0.0,
                                        max_s: max_delay_s,
                                        seed,
                                    },
                                    &link,
                                )
                                .expect("shipped parameters"),
                            )
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a run panicked"))
            .collect()
    });
    out.sort_by_key(|(s, _)| *s);
    out
}

/// From the lift to the release the ball is carried, for each of 20 sensor-noise seeds, with
/// every criterion of the paper (criteria::*): not dropped, both pads on it throughout, the
/// grip within 60–100 N, every error component of e = y − y_m within ±30 mm, the ball rises
/// more than 10 cm, comes back onto its stand within 2 cm of its start and is still there at
/// the end.
#[test]
fn the_hands_carry_the_ball_up_and_down_and_put_it_back_for_20_noise_seeds() {
    let results = runs(1..21, &PlantParams::shipped());
    assert_every_criterion(&results);
}

/// The friction compensation assumes the seals' catalogue friction; the robot's seals differ.
/// With the plant's seals at the low and the high end of the catalogues (Coulomb/breakaway
/// 10/20 kPa and 30/45 kPa, the compensation unchanged), 8 noise seeds each: the ball is held,
/// put back within 2 cm and the grip stays within 60–100 N with a margin of 5 %; the error
/// within 40 mm (on the low-friction seals, where overcompensation could make the joints
/// hunt, within the paper's 30 mm).
#[test]
fn the_ball_is_held_with_seals_at_either_end_of_the_catalogues() {
    for (coulomb, breakaway, bound) in [(10e3, 20e3, 0.030), (30e3, 45e3, 0.040)] {
        let pp = with_seals(PlantParams::shipped(), coulomb, breakaway);
        for (seed, r) in runs(1..9, &pp) {
            let what = format!(
                "seals {coulomb}/{breakaway} Pa, seed {seed}: {}",
                r.summary_line()
            );
            println!("{what}");
            assert!(r.held(), "{what}");
            assert!(r.max_error() <= bound, "{what}");
            assert!(r.grip_n.0 >= 57.0 && r.grip_n.1 <= 105.0, "{what}");
            assert!(
                r.back_at_release_m < criteria::BALL_BACK_M && r.on_stand_at_end,
                "{what}"
            );
        }
    }
}

/// In real time the set points reach the valves later than in lock-step: DDS transport, the
/// nodes' computation, a plant step. With a delay drawn per period from 0 to 10 ms on top of
/// the sample and hold, for 8 noise seeds, every criterion of the paper still holds. (The
/// margin is not much larger: docs/TOPICS.md gives the runs at 15 and 20 ms.)
#[test]
fn with_a_loop_delay_of_up_to_10_ms_every_criterion_holds_for_8_noise_seeds() {
    let results = runs_with_delay(1..9, &PlantParams::shipped(), 0.010);
    assert_every_criterion(&results);
}

/// The delay is what the real-time runs lacked when each node ran on its own timer: a
/// constant 20 ms drops the ball (the arms oscillate at about 5 Hz). Kept as a check that the
/// delay reaches the plant, so that the test above means something.
#[test]
fn a_loop_delay_of_20_ms_is_beyond_the_margin() {
    let mut pp = PlantParams::shipped();
    pp.sensor.noise_seed = 1;
    let tp = TaskParams::shipped();
    let r = ball_run::run_with_delay(
        &pp,
        &StackParams::shipped(),
        &tp,
        &ball_run::LoopDelay {
            min_s: 0.020,
            max_s: 0.020,
            seed: 1,
        },
    )
    .expect("shipped parameters");
    println!("{}", r.summary_line());
    assert!(!r.held(), "{}", r.summary_line());
}

/// A slow start over a lossy link (two hosts, 10 % of the messages lost each way, the first
/// 3 s no command reaching the bridge while the controllers already get the plant's states;
/// the loop delay up to 10 ms), 8 noise seeds. Waiting for the bridge as the nodes do (SAC
/// tracks its set points, the impedance controller starts from the measured arm, the task
/// waits), the ball is carried and put back in every run: held throughout, back within 2 cm,
/// the error within the paper's 30 mm. Stepping on as if the valves followed, the
/// controllers wind up on the error of an arm the bridge holds, and the ball falls in every
/// run (12 of 12 seeds measured).
#[test]
fn a_slow_start_over_a_lossy_link_winds_nothing_up_when_the_controllers_wait_for_the_bridge() {
    let pp = PlantParams::shipped();
    for (seed, r) in runs_over_link(1..9, &pp, 0.010, Some((0.10, 3.0, true))) {
        println!("waiting, seed {seed}: {}", r.summary_line());
        assert!(r.held(), "seed {seed}: {:?}", r.failures());
        assert!(
            r.back_at_release_m <= criteria::BALL_BACK_M
                && r.back_at_end_m <= criteria::BALL_BACK_M,
            "seed {seed}: {:?}",
            r.failures()
        );
        assert!(
            r.max_error() <= criteria::MAX_ERROR_M,
            "seed {seed}: {:?}",
            r.failures()
        );
    }
    let unaware = runs_over_link(1..9, &pp, 0.010, Some((0.10, 3.0, false)));
    for (seed, r) in &unaware {
        println!("not waiting, seed {seed}: {}", r.summary_line());
    }
    let dropped = unaware.iter().filter(|(_, r)| r.dropped).count();
    assert_eq!(
        dropped,
        unaware.len(),
        "the check can fail: not waiting, the ball falls"
    );
}
