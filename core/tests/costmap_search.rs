//! The exact searches on costmaps and under the Chebyshev cost model: A* = Dijkstra = a
//! brute-force O(n²) Dijkstra on random maps, doors as the robot profiles see them, bad
//! parameters, and pinned figures on the bundled office01 map.

use std::path::PathBuf;

use proptest::prelude::*;
use vitastar_core::costmap::{Costmap, InflationParams};
use vitastar_core::geometry::{MOVES, SQRT2, is_diagonal};
use vitastar_core::path::validate_path;
use vitastar_core::rng::SplitMix64;
use vitastar_core::search::{Mode, SearchOutput, Searcher, StepCosts};
use vitastar_core::{Cell, Grid, GridOptions, MapInfo, PlanError, Pose2, mapio, query_pairs};

mod common;
use common::{pick, random_costs, search};

/// Least cost from `s` to `t` by the O(n²) textbook Dijkstra (no heap: the unvisited cell of
/// least cost is found by a scan), with `step(target, k)` the cost of move `k` into `target`
/// (`None`: it cannot be entered). Diagonal moves need both orthogonal cells enterable.
fn brute_force(
    w: u32,
    h: u32,
    s: Cell,
    t: Cell,
    step: impl Fn(usize, usize) -> Option<f64>,
) -> Option<f64> {
    let n = (w * h) as usize;
    let idx = |c: i64, r: i64| (r * w as i64 + c) as usize;
    let inside = |c: i64, r: i64| c >= 0 && r >= 0 && c < w as i64 && r < h as i64;
    let enterable = |i: usize| step(i, 0).is_some();
    let mut dist = vec![f64::INFINITY; n];
    let mut done = vec![false; n];
    dist[idx(s.col as i64, s.row as i64)] = 0.0;
    loop {
        let u = (0..n)
            .filter(|&i| !done[i] && dist[i].is_finite())
            .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))?;
        if u == idx(t.col as i64, t.row as i64) {
            return Some(dist[u]);
        }
        done[u] = true;
        let (uc, ur) = ((u % w as usize) as i64, (u / w as usize) as i64);
        for (k, &(dc, dr)) in MOVES.iter().enumerate() {
            let (vc, vr) = (uc + dc as i64, ur + dr as i64);
            if !inside(vc, vr) {
                continue;
            }
            let v = idx(vc, vr);
            if is_diagonal(k)
                && !(enterable(idx(uc + dc as i64, ur)) && enterable(idx(uc, ur + dr as i64)))
            {
                continue;
            }
            if let Some(c) = step(v, k) {
                dist[v] = dist[v].min(dist[u] + c);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Costmap A* and Dijkstra find the brute-force least cost exactly (to rounding), agree
    /// with each other bit for bit, and return paths that cost what they report.
    #[test]
    fn costmap_astar_equals_dijkstra_equals_brute_force(
        w in 2u32..18, h in 2u32..18, seed in any::<u64>(), a in any::<u64>(), b in any::<u64>(),
        neutral in 1u32..=255, factor_milli in 0u32..=5000, allow_unknown in any::<bool>(),
    ) {
        let costs = random_costs(w, h, seed);
        let sc = StepCosts::new(neutral, f64::from(factor_milli) / 1000.0, allow_unknown).unwrap();
        let grid = sc.passable_grid(w, h, &costs).unwrap();
        let free: Vec<Cell> = (0..w * h).map(|i| Cell::new(i % w, i / w)).filter(|&c| grid.is_free(c)).collect();
        prop_assume!(!free.is_empty());
        let (s, t) = (pick(&free, a), pick(&free, b));
        let mut searcher = Searcher::new(&grid);
        let astar = search(&mut searcher, s, t, Mode::CostmapAStar { costs: &costs, step_costs: &sc }).unwrap();
        let dijkstra = search(&mut searcher, s, t, Mode::CostmapDijkstra { costs: &costs, step_costs: &sc }).unwrap();
        // The formula, evaluated independently in floating point.
        let n = f64::from(neutral);
        let f = f64::from(factor_milli) / 1000.0;
        let reference = brute_force(w, h, s, t, |v, k| {
            let c = match costs[v] {
                255 if allow_unknown => 0.0,
                c if c >= 253 => return None,
                c => f64::from(c),
            };
            let len = if is_diagonal(k) { SQRT2 } else { 1.0 };
            Some(len * (n + f * c) / n)
        });
        prop_assert_eq!(astar.found, reference.is_some());
        prop_assert_eq!(dijkstra.found, reference.is_some());
        if let Some(want) = reference {
            prop_assert_eq!(astar.cost.to_bits(), dijkstra.cost.to_bits(), "A* {} Dijkstra {}", astar.cost, dijkstra.cost);
            prop_assert!((astar.cost - want).abs() <= 1e-9 * want.max(1.0), "A* {} reference {}", astar.cost, want);
            for out in [&astar, &dijkstra] {
                validate_path(&grid, &out.path, s, t).unwrap();
                prop_assert_eq!(sc.path_cost(&costs, w, &out.path), Some(out.cost));
            }
            prop_assert!(astar.expansions <= dijkstra.expansions);
        }
    }

    /// Chebyshev A* and Dijkstra find the brute-force least number of moves.
    #[test]
    fn chebyshev_astar_equals_dijkstra_equals_brute_force(
        w in 2u32..24, h in 2u32..24, density in 0.0f64..0.45, seed in any::<u64>(), a in any::<u64>(), b in any::<u64>(),
    ) {
        let mut rng = SplitMix64::new(seed);
        let grid = Grid::from_fn(w, h, |_| !rng.chance(density)).unwrap();
        let free: Vec<Cell> = (0..w * h).map(|i| Cell::new(i % w, i / w)).filter(|&c| grid.is_free(c)).collect();
        prop_assume!(!free.is_empty());
        let (s, t) = (pick(&free, a), pick(&free, b));
        let mut searcher = Searcher::new(&grid);
        let astar = search(&mut searcher, s, t, Mode::ChebyshevAStar).unwrap();
        let dijkstra = search(&mut searcher, s, t, Mode::ChebyshevDijkstra).unwrap();
        let reference = brute_force(w, h, s, t, |v, _| grid.is_free(Cell::new(v as u32 % w, v as u32 / w)).then_some(1.0));
        prop_assert_eq!(astar.found, reference.is_some());
        prop_assert_eq!(dijkstra.found, reference.is_some());
        if let Some(want) = reference {
            prop_assert_eq!(astar.cost, want);
            prop_assert_eq!(dijkstra.cost, want);
            for out in [&astar, &dijkstra] {
                validate_path(&grid, &out.path, s, t).unwrap();
                prop_assert_eq!(out.path.len() as f64 - 1.0, out.cost);
            }
            prop_assert!(astar.expansions <= dijkstra.expansions);
        }
    }
}

/// Spot's costmap radii: inscribed 0.25 m (half of its 0.5 m width), inflation 0.70 m (the
/// profile's circumscribed 0.60 m plus its 0.10 m margin), scaling 10.
fn spot() -> InflationParams {
    InflationParams::new(0.25, 0.70, 10.0).unwrap()
}

/// A 5 m × 4 m room at 0.05 m cut by a wall 0.10 m thick across its middle, with a gap of `gap`
/// cells in the wall; start and goal on either side.
fn walled_room(gap: u32) -> (MapInfo, Grid, Cell, Cell) {
    let (w, h) = (100u32, 80u32);
    let info = MapInfo::new(w, h, 0.05, Pose2::new(0.0, 0.0, 0.0)).unwrap();
    let (lo, hi) = (50 - gap / 2, 50 - gap / 2 + gap);
    let grid = Grid::from_fn(w, h, |c| {
        let border = c.col == 0 || c.row == 0 || c.col == w - 1 || c.row == h - 1;
        let wall = (c.row == 39 || c.row == 40) && !(lo..hi).contains(&c.col);
        !(border || wall)
    })
    .unwrap();
    (info, grid, Cell::new(50, 17), Cell::new(50, 62))
}

fn costmap_plan(info: MapInfo, grid: &Grid, s: Cell, t: Cell) -> Result<SearchOutput, PlanError> {
    let cm = Costmap::from_grid(info, grid, &spot()).unwrap();
    let sc = StepCosts::ros_default(false);
    let passable = sc
        .passable_grid(info.width, info.height, cm.costs())
        .unwrap();
    let mut searcher = Searcher::new(&passable);
    search(
        &mut searcher,
        s,
        t,
        Mode::CostmapAStar {
            costs: cm.costs(),
            step_costs: &sc,
        },
    )
}

#[test]
fn a_door_of_0_9_m_is_passable_for_spot_and_a_gap_of_0_4_m_is_not() {
    // 0.9 m door: 18 cells. Spot's centre keeps 0.25 m from both jambs: a 0.4 m wide lane.
    let (info, grid, s, t) = walled_room(18);
    let out = costmap_plan(info, &grid, s, t).unwrap();
    assert!(out.found);
    // Through the middle of the door, on cells 9 cells (0.45 m) from both jambs.
    let crossing: Vec<u32> = out
        .path
        .iter()
        .copied()
        .filter(|&i| i / 100 == 39 || i / 100 == 40)
        .collect();
    assert!(
        crossing.iter().all(|&i| (47..=51).contains(&(i % 100))),
        "{crossing:?}"
    );
    // The binary grid inflated by Spot's 0.70 m closes the same door.
    let binary = grid.inflate(0.70 / 0.05);
    let mut searcher = Searcher::new(&binary);
    assert!(matches!(
        search(&mut searcher, s, t, Mode::AStar).map(|o| o.found),
        Ok(false)
    ));
    // 0.4 m gap: 8 cells, every one within 0.2 m of a jamb, inscribed for Spot.
    let (info, grid, s, t) = walled_room(8);
    let out = costmap_plan(info, &grid, s, t).unwrap();
    assert!(!out.found, "a 0.4 m gap must stay closed");
}

#[test]
fn costmap_paths_keep_clear_of_walls_when_it_is_cheap() {
    // An open corridor 2 m wide: the costmap path runs down its middle, the binary one may hug
    // a wall; both are straight here, so compare the costs instead: the costmap cost of the
    // costmap path is at most that of the binary path.
    let (w, h) = (120u32, 40u32);
    let info = MapInfo::new(w, h, 0.05, Pose2::new(0.0, 0.0, 0.0)).unwrap();
    let grid = Grid::from_fn(w, h, |c| {
        c.row > 0 && c.row < h - 1 && c.col > 0 && c.col < w - 1
    })
    .unwrap();
    let cm = Costmap::from_grid(info, &grid, &spot()).unwrap();
    let sc = StepCosts::ros_default(false);
    let passable = sc.passable_grid(w, h, cm.costs()).unwrap();
    let (s, t) = (Cell::new(10, 10), Cell::new(110, 30));
    let mut searcher = Searcher::new(&passable);
    let weighted = search(
        &mut searcher,
        s,
        t,
        Mode::CostmapAStar {
            costs: cm.costs(),
            step_costs: &sc,
        },
    )
    .unwrap();
    let binary = search(&mut searcher, s, t, Mode::AStar).unwrap();
    let binary_cost = sc.path_cost(cm.costs(), w, &binary.path).unwrap();
    assert!(
        weighted.cost < binary_cost,
        "{} vs {binary_cost}",
        weighted.cost
    );
    // Free space costs its octile length: the costmap cost is never below it.
    assert!(weighted.cost >= binary.cost);
}

#[test]
fn a_costmap_that_does_not_match_the_grid_is_refused() {
    let sc = StepCosts::ros_default(false);
    let grid = Grid::from_fn(4, 3, |_| true).unwrap();
    let mut costs = vec![0u8; 12];
    costs[5] = 254;
    let mut searcher = Searcher::new(&grid);
    let e = search(
        &mut searcher,
        Cell::new(0, 0),
        Cell::new(3, 2),
        Mode::CostmapAStar {
            costs: &costs,
            step_costs: &sc,
        },
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid parameter: the searched grid does not match the costmap at cell (1, 1): cost 254 is impassable but the grid has the cell free"
    );
    let e = search(
        &mut searcher,
        Cell::new(0, 0),
        Cell::new(3, 2),
        Mode::CostmapDijkstra {
            costs: &costs[..5],
            step_costs: &sc,
        },
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid parameter: the costmap has 5 cells but the searched grid 4 x 3 has 12"
    );
}

#[test]
fn bad_cost_parameters_give_clear_errors() {
    let msg = |e: &dyn std::fmt::Display| e.to_string();
    assert_eq!(
        msg(&InflationParams::new(-0.1, 0.7, 10.0).unwrap_err()),
        "inscribed_radius_m must be a finite number of metres >= 0, got -0.1"
    );
    assert_eq!(
        msg(&InflationParams::new(0.25, f64::NAN, 10.0).unwrap_err()),
        "inflation_radius_m must be a finite number of metres >= 0, got NaN"
    );
    assert_eq!(
        msg(&InflationParams::new(0.8, 0.7, 10.0).unwrap_err()),
        "inscribed_radius_m (0.8 m) must not be larger than inflation_radius_m (0.7 m)"
    );
    assert_eq!(
        msg(&StepCosts::new(50, -3.0, false).unwrap_err()),
        "invalid parameter: cost_factor must be a finite number in [0, 100], got -3"
    );
    assert_eq!(
        msg(&StepCosts::new(0, 3.0, false).unwrap_err()),
        "invalid parameter: neutral_cost must be an integer in 1..=255, got 0"
    );
}

fn office01() -> (MapInfo, Grid) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../maps/mrpb/office01/map.yaml");
    let occ = mapio::load_map_yaml(path).unwrap();
    let grid = Grid::from_occupancy(&occ, &GridOptions::default()).unwrap();
    (occ.info, grid)
}

/// Pinned figures on office01 with Spot's radii and ROS's cost model (the first five protocol
/// pairs of seed 2023 on the costmap's passable grid): any change to the costmap, the step
/// costs, the keys or the tie-breaking shows here.
#[test]
fn pinned_costmap_and_chebyshev_figures_on_office01() {
    let (info, grid) = office01();
    let cm = Costmap::from_grid(info, &grid, &spot()).unwrap();
    let sc = StepCosts::ros_default(false);
    let passable = sc
        .passable_grid(info.width, info.height, cm.costs())
        .unwrap();
    let pairs = query_pairs::random_pairs(&passable, 5, 2023, 0.25).unwrap();
    let mut searcher = Searcher::new(&passable);
    let mut got = Vec::new();
    for p in &pairs {
        let a = search(
            &mut searcher,
            p.start,
            p.goal,
            Mode::CostmapAStar {
                costs: cm.costs(),
                step_costs: &sc,
            },
        )
        .unwrap();
        let d = search(
            &mut searcher,
            p.start,
            p.goal,
            Mode::CostmapDijkstra {
                costs: cm.costs(),
                step_costs: &sc,
            },
        )
        .unwrap();
        let c = search(&mut searcher, p.start, p.goal, Mode::ChebyshevAStar).unwrap();
        assert!(a.found && d.found && c.found);
        assert_eq!(a.cost.to_bits(), d.cost.to_bits());
        got.push((
            format!("{:.6}", a.cost),
            a.expansions,
            d.expansions,
            c.cost as u64,
            c.expansions,
        ));
    }
    let want = [
        ("263.092410", 7146, 12312, 159, 5665),
        ("417.565101", 20311, 26672, 236, 15269),
        ("458.016130", 13471, 39693, 336, 23894),
        ("879.259304", 40446, 47666, 545, 41270),
        ("680.856346", 43074, 50995, 281, 9880),
    ]
    .map(|(c, a, d, m, e)| (c.to_string(), a, d, m, e));
    assert_eq!(got, want.to_vec());
}
