//! The search: exactness (A* == Dijkstra), path validity, the guided mode's semantics, pinned
//! expansion counts, and errors.

use proptest::prelude::*;
use vitastar_core::geometry::{SQRT2, octile};
use vitastar_core::path::validate_path;
use vitastar_core::search::{self, Mode, SearchObserver, SearchParams, Searcher};
use vitastar_core::{Cell, Grid, PlanError};

fn grid_from_rows(rows: &[&str]) -> Grid {
    let h = rows.len() as u32;
    let w = rows[0].len() as u32;
    Grid::from_fn(w, h, |c| {
        rows[c.row as usize].as_bytes()[c.col as usize] == b'.'
    })
    .unwrap()
}

fn random_grid(w: u32, h: u32, density: f64, seed: u64) -> Grid {
    let mut rng = vitastar_core::rng::SplitMix64::new(seed);
    Grid::from_fn(w, h, |_| !rng.chance(density)).unwrap()
}

/// The error of an A* query.
fn astar_err(s: &mut Searcher, start: Cell, goal: Cell) -> PlanError {
    s.search(
        start,
        goal,
        Mode::AStar,
        &SearchParams::default(),
        &mut search::NoObserver,
    )
    .unwrap_err()
}

/// One exact search (A* or Dijkstra) that must succeed.
fn exact(g: &Grid, start: Cell, goal: Cell, mode: Mode) -> search::SearchOutput {
    search::search(g, start, goal, mode, &SearchParams::default()).unwrap()
}

fn free_cells(g: &Grid) -> Vec<Cell> {
    (0..g.len())
        .filter(|&i| g.free_cells()[i] != 0)
        .map(|i| g.cell(i))
        .collect()
}

#[test]
fn open_map_astar_is_a_straight_octile_line() {
    let g = Grid::from_fn(20, 10, |_| true).unwrap();
    let out = exact(&g, Cell::new(0, 0), Cell::new(19, 9), Mode::AStar);
    assert!(out.found);
    assert!((out.cost - (10.0 + 9.0 * SQRT2)).abs() < 1e-9);
    assert_eq!(out.path.len(), 20);
    // Ties go to the node nearer the goal: A* walks straight to it.
    assert_eq!(out.expansions, 20);
    validate_path(&g, &out.path, Cell::new(0, 0), Cell::new(19, 9)).unwrap();
}

#[test]
fn no_corner_cutting() {
    // The diagonal (0,0)->(1,1) passes between two blocked cells.
    let g = grid_from_rows(&[".#", "#."]);
    let err = Searcher::new(&g)
        .search(
            Cell::new(0, 0),
            Cell::new(1, 1),
            Mode::AStar,
            &SearchParams::default(),
            &mut search::NoObserver,
        )
        .unwrap();
    assert!(!err.found);
    // One blocked orthogonal neighbour is enough to forbid the diagonal.
    let g = grid_from_rows(&["..", "#."]);
    let out = exact(&g, Cell::new(0, 0), Cell::new(1, 1), Mode::AStar);
    assert!(out.found);
    assert_eq!(out.path.len(), 3, "must go around the corner");
    assert!((out.cost - 2.0).abs() < 1e-12);
}

#[test]
fn pinned_expansions_on_a_fixture_map() {
    let g = grid_from_rows(&[
        "....................",
        "..#######..........#",
        "........#....####..#",
        "..####..#.......#...",
        "..#.....#####...#...",
        "..#.............#...",
        "..######..#######...",
        "..........#.........",
    ]);
    let (s, t) = (Cell::new(0, 7), Cell::new(19, 0));
    let a = exact(&g, s, t, Mode::AStar);
    let d = exact(&g, s, t, Mode::Dijkstra);
    assert!((a.cost - d.cost).abs() < 1e-9);
    validate_path(&g, &a.path, s, t).unwrap();
    // Deterministic: pinned counts (change only with a deliberate change of the definition).
    assert_eq!(
        (a.expansions, d.expansions),
        (PINNED_A, PINNED_D),
        "cost {}",
        a.cost
    );
    let again = exact(&g, s, t, Mode::AStar);
    assert_eq!(again.closed, a.closed);
}
const PINNED_A: usize = 64;
const PINNED_D: usize = 96;

#[test]
fn guided_with_unit_cost_expands_like_astar() {
    for seed in 0..20 {
        let g = random_grid(40, 30, 0.3, seed);
        let cells = free_cells(&g);
        let (s, t) = (cells[0], cells[cells.len() - 1]);
        let ones = vec![1.0f32; g.len()];
        let mut sr = Searcher::new(&g);
        let a = sr
            .search(
                s,
                t,
                Mode::AStar,
                &SearchParams::default(),
                &mut search::NoObserver,
            )
            .unwrap();
        let gd = sr
            .search(
                s,
                t,
                Mode::Guided {
                    cost: &ones,
                    alpha: 0.5,
                },
                &SearchParams::default(),
                &mut search::NoObserver,
            )
            .unwrap();
        // Same order up to the rounding of near-ties: same cost, nearly the same expansions.
        assert!((a.cost - gd.cost).abs() < 1e-9, "seed {seed}");
        let diff = a.expansions.abs_diff(gd.expansions) as f64;
        assert!(
            diff <= 0.1 * a.expansions as f64,
            "seed {seed}: {} vs {}",
            a.expansions,
            gd.expansions
        );
    }
}

#[test]
fn guidance_steers_the_search() {
    // An open map with a U-shaped wall: guidance cheap along the detour reduces expansions.
    let g = Grid::from_fn(60, 60, |c| !(c.col == 30 && c.row > 5)).unwrap();
    let (s, t) = (Cell::new(10, 50), Cell::new(50, 50));
    let a = exact(&g, s, t, Mode::AStar);
    let astar_path: std::collections::HashSet<u32> = a.path.iter().copied().collect();
    let cost: Vec<f32> = (0..g.len() as u32)
        .map(|i| if astar_path.contains(&i) { 0.05 } else { 1.0 })
        .collect();
    let gd = search::search(
        &g,
        s,
        t,
        Mode::Guided {
            cost: &cost,
            alpha: 0.5,
        },
        &SearchParams::default(),
    )
    .unwrap();
    assert!(gd.found);
    validate_path(&g, &gd.path, s, t).unwrap();
    assert!(
        gd.expansions * 4 < a.expansions * 3,
        "guided {} vs A* {}",
        gd.expansions,
        a.expansions
    );
}

#[test]
fn observer_sees_a_consistent_story() {
    #[derive(Default)]
    struct Log {
        open: std::collections::HashMap<u32, f64>,
        closed: Vec<u32>,
        bad: usize,
    }
    impl SearchObserver for Log {
        fn opened(&mut self, n: u32, f: f64) {
            if self.open.insert(n, f).is_some() {
                self.bad += 1;
            }
        }
        fn updated(&mut self, n: u32, old: f64, new: f64) {
            match self.open.get(&n) {
                Some(&f) if f == old && new < old => {
                    self.open.insert(n, new);
                }
                _ => self.bad += 1,
            }
        }
        fn closed(&mut self, n: u32, f: f64) {
            // The selected node is open and has the smallest key.
            let min = self.open.values().cloned().fold(f64::INFINITY, f64::min);
            if self.open.remove(&n) != Some(f) || f > min {
                self.bad += 1;
            }
            self.closed.push(n);
        }
    }
    let g = random_grid(30, 30, 0.25, 3);
    let cells = free_cells(&g);
    let cost: Vec<f32> = (0..g.len())
        .map(|i| 0.2 + 0.8 * ((i * 7919) % 97) as f32 / 97.0)
        .collect();
    let mut log = Log::default();
    let out = Searcher::new(&g)
        .search(
            cells[0],
            cells[cells.len() / 2],
            Mode::Guided {
                cost: &cost,
                alpha: 0.5,
            },
            &SearchParams::default(),
            &mut log,
        )
        .unwrap();
    assert_eq!(log.bad, 0);
    assert_eq!(log.closed, out.closed);
}

#[test]
fn expansion_limit_stops_the_search() {
    let g = Grid::from_fn(50, 50, |_| true).unwrap();
    let out = search::search(
        &g,
        Cell::new(0, 0),
        Cell::new(49, 49),
        Mode::Dijkstra,
        &SearchParams {
            max_expansions: Some(100),
        },
    )
    .unwrap();
    assert!(!out.found);
    assert_eq!(out.expansions, 100);
    assert!(out.path.is_empty());
}

#[test]
fn errors_are_typed() {
    let g = grid_from_rows(&["..#..", "..#..", "..#.."]);
    let mut s = Searcher::new(&g);
    let p = SearchParams::default();
    let e = astar_err(&mut s, Cell::new(9, 0), Cell::new(0, 0));
    assert!(matches!(e, PlanError::CellOutsideMap { .. }), "{e}");
    assert!(e.to_string().contains("outside the 5 x 3 map"), "{e}");
    let e = astar_err(&mut s, Cell::new(0, 0), Cell::new(2, 1));
    assert_eq!(e.to_string(), "goal cell (2, 1) is inside an obstacle");
    let out = s
        .search(
            Cell::new(0, 0),
            Cell::new(4, 2),
            Mode::AStar,
            &p,
            &mut search::NoObserver,
        )
        .unwrap();
    assert!(!out.found);
    assert_eq!(out.expansions, 6, "the whole left component is explored");
    // A guided search from (0, 0) to (1, 1) with the given guidance.
    let mut guided = |cost: &[f32]| {
        s.search(
            Cell::new(0, 0),
            Cell::new(1, 1),
            Mode::Guided { cost, alpha: 0.5 },
            &p,
            &mut search::NoObserver,
        )
    };
    let bad = vec![0.0f32; g.len()];
    let e = guided(&bad).unwrap_err();
    assert!(
        matches!(e, PlanError::GuidanceValue { index: 0, .. }),
        "{e}"
    );
    // One bad value at the end of an otherwise valid map is found, with its index.
    let mut late = vec![0.5f32; g.len()];
    late[g.len() - 1] = f32::INFINITY;
    let e = guided(&late).unwrap_err();
    assert!(
        matches!(e, PlanError::GuidanceValue { index, value } if index == g.len() - 1 && value == f32::INFINITY),
        "{e}"
    );
    let nan = vec![f32::NAN; g.len()];
    assert!(guided(&nan).is_err());
    let short = vec![0.5f32; 3];
    let e = guided(&short).unwrap_err();
    assert_eq!(
        e,
        PlanError::GuidanceSize {
            expected: 15,
            actual: 3
        }
    );
}

#[test]
fn start_equals_goal() {
    let g = Grid::from_fn(3, 3, |_| true).unwrap();
    let out = exact(&g, Cell::new(1, 1), Cell::new(1, 1), Mode::AStar);
    assert!(out.found);
    assert_eq!(out.path, vec![4]);
    assert_eq!(out.cost, 0.0);
    assert_eq!(out.expansions, 1);
}

/// Dijkstra from scratch (a plain O(n²) reference without a heap), octile costs, corner rule.
fn reference_distance(g: &Grid, s: Cell, t: Cell) -> Option<f64> {
    let n = g.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut done = vec![false; n];
    dist[g.index(s)] = 0.0;
    loop {
        let mut u = usize::MAX;
        for i in 0..n {
            if !done[i] && dist[i].is_finite() && (u == usize::MAX || dist[i] < dist[u]) {
                u = i;
            }
        }
        if u == usize::MAX {
            return None;
        }
        if u == g.index(t) {
            return Some(dist[u]);
        }
        done[u] = true;
        let c = g.cell(u);
        for dr in -1i32..=1 {
            for dc in -1i32..=1 {
                // Off the map on the low side: no cell; on the high side `is_free` says no.
                let (Some(nc), Some(nr)) =
                    (c.col.checked_add_signed(dc), c.row.checked_add_signed(dr))
                else {
                    continue;
                };
                let v = Cell::new(nc, nr);
                let diagonal = dr != 0 && dc != 0;
                if v == c
                    || !g.is_free(v)
                    || diagonal
                        && !(g.is_free(Cell::new(nc, c.row)) && g.is_free(Cell::new(c.col, nr)))
                {
                    continue;
                }
                let len = if diagonal { SQRT2 } else { 1.0 };
                let vi = g.index(v);
                if dist[u] + len < dist[vi] {
                    dist[vi] = dist[u] + len;
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn astar_equals_dijkstra_and_paths_are_valid(w in 2u32..40, h in 2u32..40, density in 0.0f64..0.45, seed in any::<u64>(), a in any::<u64>(), b in any::<u64>()) {
        let g = random_grid(w, h, density, seed);
        let cells = free_cells(&g);
        prop_assume!(cells.len() >= 2);
        let s = cells[(a % cells.len() as u64) as usize];
        let t = cells[(b % cells.len() as u64) as usize];
        let mut sr = Searcher::new(&g);
        let p = SearchParams::default();
        let astar = sr.search(s, t, Mode::AStar, &p, &mut search::NoObserver).unwrap();
        let dijk = sr.search(s, t, Mode::Dijkstra, &p, &mut search::NoObserver).unwrap();
        let reference = reference_distance(&g, s, t);
        prop_assert_eq!(astar.found, reference.is_some());
        prop_assert_eq!(dijk.found, reference.is_some());
        if let Some(d) = reference {
            prop_assert!((astar.cost - d).abs() < 1e-9, "A* {} vs reference {}", astar.cost, d);
            prop_assert!((dijk.cost - d).abs() < 1e-9);
            prop_assert!(astar.expansions <= dijk.expansions);
            validate_path(&g, &astar.path, s, t).map_err(TestCaseError::fail)?;
            validate_path(&g, &dijk.path, s, t).map_err(TestCaseError::fail)?;
            prop_assert!(astar.cost + 1e-9 >= octile(s, t));
        }
        // Guided search with any valid guidance still finds a valid path when one exists.
        let mut rng = vitastar_core::rng::SplitMix64::new(seed ^ 0xabc);
        let cost: Vec<f32> = (0..g.len()).map(|_| (0.01 + 0.99 * rng.next_f64()) as f32).collect();
        let gd = sr.search(s, t, Mode::Guided { cost: &cost, alpha: 0.5 }, &p, &mut search::NoObserver).unwrap();
        prop_assert_eq!(gd.found, reference.is_some());
        if let Some(d) = reference {
            validate_path(&g, &gd.path, s, t).map_err(TestCaseError::fail)?;
            prop_assert!(gd.cost + 1e-9 >= d);
        }
    }
}
