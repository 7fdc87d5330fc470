//! The maximal controlled-invariant set on a growth-bound abstraction (successor blocks,
//! predecessors enumerated over them) equals the greatest fixed point computed by its
//! definition, and the safety controller keeps every sampled closed loop out of the wall.

mod common;

use tempo::abstraction::{ActionId, GrowthBound};
use tempo::grid::CellId;
use tempo::spec::AbstractSpec;
use tempo::synthesis::safety::{Invariance, Preference};

#[test]
fn the_invariant_set_of_the_vehicle_maze_equals_its_definition() {
    let system = common::vehicle();
    let (grid, actions, spec) = common::small_vehicle_maze();
    let safe_set = spec.safe_set(&grid);
    let abs = GrowthBound::new(0.1)
        .build_avoiding(&system, &grid, &actions, &safe_set, &|_| {})
        .unwrap();
    let cells = AbstractSpec::new(&grid, &spec);
    let safe: Vec<bool> = grid.cells().map(|c| !cells.is_obstacle(c)).collect();
    let got = Invariance::maximal(&abs, &safe);
    // By definition: shrink until every cell left has an action whose successors stay.
    let mut want = safe.clone();
    loop {
        let next: Vec<bool> = grid
            .cells()
            .map(|c| {
                want[c.index()]
                    && (0..actions.len() as u32).any(|a| {
                        let s = abs.successors(c, ActionId(a));
                        !s.is_empty() && s.iter().all(|q| want[q.index()])
                    })
            })
            .collect();
        if next == want {
            break;
        }
        want = next;
    }
    assert_eq!(got.inside, want);
    let (size, safe_cells) = (got.size(), safe.iter().filter(|&&s| s).count());
    // Not trivial: the box's faces and the wall's sides are lost, most of the plane kept.
    assert!(
        size < safe_cells && 2 * size > safe_cells,
        "{size} of {safe_cells}"
    );
    let lengths = actions.timesteps().to_vec();
    let controller = got.controller(&abs, &lengths, Preference::Longest);
    let mut rng = <rand::rngs::Xoshiro256PlusPlus as rand::SeedableRng>::seed_from_u64(3);
    let mut steps = 0;
    for start in grid.cells().filter(|c| got.inside[c.index()]).step_by(7) {
        let b = grid.cell_box(start);
        let mut x: [f64; 3] =
            std::array::from_fn(|i| rand::RngExt::random_range(&mut rng, b.lower[i]..=b.upper[i]));
        for _ in 0..20 {
            let cell: CellId = grid.cell_of(&x).expect("the loop stays in X");
            let a = controller[cell.index()].expect("every visited cell is in the set");
            let (u, tau) = (actions.input(a), actions.timestep(a));
            let terms = tempo::system::ControlSystem::input_terms(&system, u);
            let fine = 100;
            for _ in 0..fine {
                x = tempo::system::ControlSystem::rk4_steps(
                    &system,
                    &x,
                    &terms,
                    tau / f64::from(fine),
                    1,
                );
                assert!(safe_set.contains_point(&x), "{x:?} left the safe set");
            }
            steps += 1;
        }
    }
    assert!(steps > 10_000, "{steps} controller steps");
}
