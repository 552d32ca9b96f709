//! The sweep is seeded and repeatable, and its shards are slices of the same draw: four runs
//! of the shipped ranges, whole and as two shards, give the same rows (drawn values and
//! outcomes) bit for bit.

use pneumarm_stack::sweep::{self, Ranges};

#[test]
fn shards_of_a_sweep_give_the_rows_of_the_whole() {
    let ranges = Ranges::shipped();
    let whole = sweep::run(&ranges, 11, &sweep::shard_runs(4, None), 2, &|_, _| {});
    let mut sliced = sweep::run(
        &ranges,
        11,
        &sweep::shard_runs(4, Some((1, 2))),
        1,
        &|_, _| {},
    );
    sliced.extend(sweep::run(
        &ranges,
        11,
        &sweep::shard_runs(4, Some((2, 2))),
        1,
        &|_, _| {},
    ));
    sliced.sort_by_key(|r| r.run);
    assert_eq!(sweep::csv(&whole), sweep::csv(&sliced));
    let rows = sweep::read_csv(&sweep::csv(&whole)).unwrap();
    assert_eq!(rows.len(), 4);
    for r in &whole {
        println!("run {}: held {}, {}", r.run, r.held(), r.why());
        assert!(r.result.is_ok(), "run {}: {:?}", r.run, r.result);
        assert!(r.drawn.contains_key("ball.mass_kg"));
    }
    // Another seed draws other plants.
    let other = sweep::run(&ranges, 12, &[0], 1, &|_, _| {});
    assert_ne!(other[0].drawn, whole[0].drawn);
}
