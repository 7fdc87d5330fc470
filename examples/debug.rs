use tempo::abstraction::*;
use tempo::geometry::Hyperbox;
use tempo::grid::*;
use tempo::system::*;
fn main() {
    let d = Hyperbox::new([-0.1, -0.1, -3.541592653589793], [10.1, 10.1, 3.541592653589793]).unwrap();
    let g = Grid::new(d, [0.2, 0.2, 0.2]).unwrap();
    let b = Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap();
    let acts = ActionSet::grid(&b, &[InputSpacing::Step(0.3), InputSpacing::Step(0.3)], vec![0.8]).unwrap();
    let abs = GrowthBound { max_substep: 0.04 }.build(&Vehicle, &g, &acts, &|_| {}).unwrap();
    let radii = GrowthBound::radii(&Vehicle, &g, &acts);
    let cell = g.cell_of(&[8.8, 0.6, 0.05]).unwrap();
    println!("cell {:?} idx {:?} box {}", cell, g.multi_index(cell), g.cell_box(cell));
    for a in acts.ids() {
        let s = abs.successors(cell, a);
        if acts.input(a)[1].abs() < 1e-9 {
            println!("u {:?} r {:?} succ {:?}", acts.input(a), radii[a.index()], s.iter().map(|c| g.multi_index(*c)).collect::<Vec<_>>());
        }
    }
}
