//! Jump point search against A*: the same optimal lengths (exact step counts), valid paths of
//! the search's moves, the same errors, and far fewer expansions on open maps.

use std::path::PathBuf;

use proptest::prelude::*;
use vitastar_core::geometry::path_steps;
use vitastar_core::path::validate_path;
use vitastar_core::search::{Mode, NoObserver, SearchOutput, SearchParams, Searcher};
use vitastar_core::{Cell, Grid, GridOptions, PlanError, PlanningMap, mapio, query_pairs};

fn random_grid(w: u32, h: u32, density: f64, seed: u64) -> Grid {
    let mut rng = vitastar_core::rng::SplitMix64::new(seed);
    Grid::from_fn(w, h, |_| !rng.chance(density)).unwrap()
}

fn run(s: &mut Searcher, a: Cell, b: Cell, mode: Mode) -> SearchOutput {
    s.search(a, b, mode, &SearchParams::default(), &mut NoObserver)
        .unwrap()
}

/// JPS and A* agree on one query: found, the exact step counts of the path (so the length is
/// the same number), a valid path from start to goal. Returns (JPS, A*) expansions.
fn agree(g: &Grid, s: &mut Searcher, a: Cell, b: Cell) -> Result<(usize, usize), String> {
    let astar = run(s, a, b, Mode::AStar);
    let jps = run(s, a, b, Mode::Jps);
    if jps.found != astar.found {
        return Err(format!(
            "{a} -> {b}: found {} vs A* {}",
            jps.found, astar.found
        ));
    }
    if astar.found {
        validate_path(g, &jps.path, a, b)?;
        let (js, as_) = (
            path_steps(g.width, &jps.path),
            path_steps(g.width, &astar.path),
        );
        if js != as_ {
            return Err(format!("{a} -> {b}: steps {js:?} vs A* {as_:?}"));
        }
        if (jps.cost - astar.cost).abs() > 1e-9 {
            return Err(format!(
                "{a} -> {b}: cost {} vs A* {}",
                jps.cost, astar.cost
            ));
        }
        if jps.closed.len() != jps.expansions || jps.scanned == 0 && a != b {
            return Err(format!(
                "{a} -> {b}: counts {} / {} / {}",
                jps.expansions,
                jps.closed.len(),
                jps.scanned
            ));
        }
    } else if !jps.path.is_empty() {
        return Err("a path where there is none".into());
    }
    Ok((jps.expansions, astar.expansions))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn jps_lengths_equal_astar_on_random_maps(w in 1u32..48, h in 1u32..48, density in 0.0f64..0.5, seed in any::<u64>()) {
        let g = random_grid(w, h, density, seed);
        let cells: Vec<Cell> = (0..g.len()).filter(|&i| g.free_cells()[i] != 0).map(|i| g.cell(i)).collect();
        prop_assume!(!cells.is_empty());
        let mut rng = vitastar_core::rng::SplitMix64::new(seed ^ 0x5eed);
        let mut s = Searcher::new(&g);
        for _ in 0..8 {
            let a = cells[rng.below(cells.len() as u64) as usize];
            let b = cells[rng.below(cells.len() as u64) as usize];
            agree(&g, &mut s, a, b).map_err(TestCaseError::fail)?;
        }
    }
}

#[test]
fn jps_equals_astar_on_the_mrpb_maps_and_expands_less() {
    for id in ["office01", "room02", "office02", "maze", "mall"] {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../maps/mrpb")
            .join(id)
            .join("map.yaml");
        let occ = mapio::load_map_yaml(path).unwrap();
        let map = PlanningMap::from_occupancy(&occ, &GridOptions::default()).unwrap();
        let pairs = query_pairs::random_pairs(&map.grid, 25, 2023, 0.25).unwrap();
        let mut s = Searcher::new(&map.grid);
        let (mut jps, mut astar) = (0, 0);
        for p in &pairs {
            let (j, a) =
                agree(&map.grid, &mut s, p.start, p.goal).unwrap_or_else(|e| panic!("{id}: {e}"));
            jps += j;
            astar += a;
        }
        assert!(
            jps * 4 < astar,
            "{id}: JPS expanded {jps} jump points against A*'s {astar} cells"
        );
    }
}

#[test]
fn jps_on_an_open_map_jumps_straight_to_the_goal() {
    let g = Grid::from_fn(50, 20, |_| true).unwrap();
    let mut s = Searcher::new(&g);
    let out = run(&mut s, Cell::new(0, 0), Cell::new(49, 19), Mode::Jps);
    // One diagonal scan from the start reaches the row of the goal's straight line: the start,
    // that turning point and the goal.
    assert_eq!(out.expansions, 3);
    assert_eq!(path_steps(g.width, &out.path), (30, 19));
    assert_eq!(out.path.len(), 50);
}

#[test]
fn jps_refuses_the_same_endpoints_as_astar() {
    let g = Grid::from_fn(4, 4, |c| c != Cell::new(2, 2)).unwrap();
    let mut s = Searcher::new(&g);
    let p = SearchParams::default();
    for (a, b) in [
        (Cell::new(9, 0), Cell::new(0, 0)),
        (Cell::new(0, 0), Cell::new(2, 2)),
    ] {
        let astar = s
            .search(a, b, Mode::AStar, &p, &mut NoObserver)
            .unwrap_err();
        let jps = s.search(a, b, Mode::Jps, &p, &mut NoObserver).unwrap_err();
        assert_eq!(jps, astar);
        assert!(matches!(
            jps,
            PlanError::CellOutsideMap { .. } | PlanError::Occupied { .. }
        ));
    }
    // Start equals goal: one expansion, a one-cell path.
    let out = run(&mut s, Cell::new(1, 1), Cell::new(1, 1), Mode::Jps);
    assert_eq!(
        (out.found, out.expansions, out.path.len(), out.cost),
        (true, 1, 1, 0.0)
    );
}
