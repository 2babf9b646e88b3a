//! The guided search on costmaps ([`Mode::CostmapGuided`]) and the cost-aware path shortening
//! ([`shorten_on_costmap`]): pinned expansion counts on small maps, the exact costmap optimum
//! with a constant guidance and α = 1, the two guidance forms alike, and shortened costs never
//! above the search's on random costmaps.

use proptest::prelude::*;
use vitastar_core::costmap::{Costmap, InflationParams};
use vitastar_core::path::shorten::{
    DEFAULT_PASSES, DEFAULT_WINDOW, shorten_after, shorten_on_costmap,
};
use vitastar_core::path::validate_path;
use vitastar_core::rng::SplitMix64;
use vitastar_core::search::{Mode, Searcher, StepCosts};
use vitastar_core::{Cell, Grid, MapInfo, PlanError, Pose2};

mod common;
use common::{pick, random_costs, search};

/// A room with one wall and Spot's costmap around it: 40 × 24 cells at 0.05 m, a wall across
/// columns 8..32 on rows 11 and 12, inflated with inscribed 0.25 m, inflation 0.70 m.
fn room() -> (Grid, Vec<u8>, StepCosts) {
    let (w, h) = (40u32, 24u32);
    let info = MapInfo::new(w, h, 0.05, Pose2::new(0.0, 0.0, 0.0)).unwrap();
    let grid = Grid::from_fn(w, h, |c| {
        !((11..=12).contains(&c.row) && (8..32).contains(&c.col))
    })
    .unwrap();
    let cm = Costmap::from_grid(
        info,
        &grid,
        &InflationParams::new(0.25, 0.70, 10.0).unwrap(),
    )
    .unwrap();
    let sc = StepCosts::ros_default(false);
    let passable = sc.passable_grid(w, h, cm.costs()).unwrap();
    (passable, cm.costs().to_vec(), sc)
}

/// Pinned figures of the guided costmap search on the room: a constant guidance (wastar's
/// 0.5) and a guidance low on a band through the wall's left end, at the planners' α 0.5 and the
/// small maps' 0.2. Any change in the search's keys, order or step costs moves them.
#[test]
fn pinned_expansions_on_a_small_costmap() {
    let (grid, costs, sc) = room();
    let (s, t) = (Cell::new(20, 2), Cell::new(20, 21));
    let mut searcher = Searcher::new(&grid);
    let exact = search(
        &mut searcher,
        s,
        t,
        Mode::CostmapAStar {
            costs: &costs,
            step_costs: &sc,
        },
    )
    .unwrap();
    let constant = vec![0.5f32; grid.len()];
    let band: Vec<f32> = (0..grid.len() as u32)
        .map(|i| {
            if (i % 40).abs_diff(3) <= 1 {
                0.05
            } else {
                0.95
            }
        })
        .collect();
    let mut got = vec![("astar", exact.expansions, exact.cost)];
    for (name, cost, alpha) in [
        ("constant 0.5", &constant, 0.5),
        ("constant 0.2", &constant, 0.2),
        ("band 0.5", &band, 0.5),
        ("band 0.2", &band, 0.2),
    ] {
        let out = search(
            &mut searcher,
            s,
            t,
            Mode::CostmapGuided {
                cost,
                alpha,
                costs: &costs,
                step_costs: &sc,
            },
        )
        .unwrap();
        assert!(out.found, "{name}");
        validate_path(&grid, &out.path, s, t).unwrap();
        assert_eq!(
            sc.path_cost(&costs, grid.width, &out.path),
            Some(out.cost),
            "{name}"
        );
        assert!(
            out.cost >= exact.cost - 1e-9,
            "{name}: {} < {}",
            out.cost,
            exact.cost
        );
        got.push((name, out.expansions, out.cost));
    }
    let counts: Vec<(&str, usize)> = got.iter().map(|&(n, e, _)| (n, e)).collect();
    assert_eq!(
        counts,
        vec![
            ("astar", 505),
            ("constant 0.5", 378),
            ("constant 0.2", 287),
            ("band 0.5", 378),
            ("band 0.2", 208),
        ],
        "costs {got:?}"
    );
}

/// The guidance as steps of the cost grid is the same search as its values, bit for bit, and
/// `Mode::on_costmap` turns each binary mode into its costmap form (JPS and Chebyshev refused).
#[test]
fn guidance_forms_and_on_costmap() {
    let (grid, costs, sc) = room();
    let mut rng = SplitMix64::new(5);
    let steps: Vec<u16> = (0..grid.len())
        .map(|_| 1 + rng.below(65535) as u16)
        .collect();
    let values: Vec<f32> = steps
        .iter()
        .map(|&k| vitastar_core::cost::from_u16(k))
        .collect();
    let mut searcher = Searcher::new(&grid);
    let (s, t) = (Cell::new(1, 1), Cell::new(38, 22));
    let a = search(
        &mut searcher,
        s,
        t,
        Mode::GuidedSteps {
            steps: &steps,
            alpha: 0.5,
        }
        .on_costmap(&costs, &sc)
        .unwrap(),
    )
    .unwrap();
    let b = search(
        &mut searcher,
        s,
        t,
        Mode::Guided {
            cost: &values,
            alpha: 0.5,
        }
        .on_costmap(&costs, &sc)
        .unwrap(),
    )
    .unwrap();
    assert!(a.found);
    assert_eq!(
        (&a.path, a.cost.to_bits(), a.expansions, &a.closed),
        (&b.path, b.cost.to_bits(), b.expansions, &b.closed)
    );
    assert_eq!(
        Mode::AStar.on_costmap(&costs, &sc).unwrap().name(),
        "costmap-astar"
    );
    assert_eq!(
        Mode::Dijkstra.on_costmap(&costs, &sc).unwrap().name(),
        "costmap-dijkstra"
    );
    for m in [Mode::Jps, Mode::ChebyshevAStar, Mode::ChebyshevDijkstra] {
        let e = m.on_costmap(&costs, &sc).unwrap_err().to_string();
        assert!(e.contains("has no costmap form"), "{e}");
    }
    // Bad guidance and a costmap of another size are errors, not panics.
    let mut bad = values.clone();
    bad[7] = 0.0;
    let e = search(
        &mut searcher,
        s,
        t,
        Mode::CostmapGuided {
            cost: &bad,
            alpha: 0.5,
            costs: &costs,
            step_costs: &sc,
        },
    )
    .unwrap_err();
    assert!(
        matches!(e, PlanError::GuidanceValue { index: 7, .. }),
        "{e}"
    );
    let e = search(
        &mut searcher,
        s,
        t,
        Mode::CostmapGuided {
            cost: &values,
            alpha: 0.5,
            costs: &costs[1..],
            step_costs: &sc,
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("the costmap has"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// With a constant guidance and α = 1 (pure g) the guided costmap search is a costmap
    /// Dijkstra: it finds the exact costmap optimum. With C ≡ 1 and any α its keys are an
    /// affine function of costmap A*'s (α > 0) and it finds the optimum too. Every path is valid
    /// and costs what the search reports; the shortening never makes it cost more.
    #[test]
    fn constant_guidance_with_pure_g_is_the_costmap_optimum(
        w in 2u32..20, h in 2u32..20, seed in any::<u64>(), a in any::<u64>(), b in any::<u64>(),
        neutral in 1u32..=255, factor_milli in 0u32..=5000, c in 0.01f32..=1.0,
    ) {
        let costs = random_costs(w, h, seed);
        let sc = StepCosts::new(neutral, f64::from(factor_milli) / 1000.0, false).unwrap();
        let grid = sc.passable_grid(w, h, &costs).unwrap();
        let free: Vec<Cell> = (0..w * h).map(|i| Cell::new(i % w, i / w)).filter(|&c| grid.is_free(c)).collect();
        prop_assume!(!free.is_empty());
        let (s, t) = (pick(&free, a), pick(&free, b));
        let mut searcher = Searcher::new(&grid);
        let exact = search(&mut searcher, s, t, Mode::CostmapAStar { costs: &costs, step_costs: &sc }).unwrap();
        let constant = vec![c; grid.len()];
        let ones = vec![1.0f32; grid.len()];
        for (cost, alpha) in [(&constant, 1.0), (&ones, 0.5), (&ones, 1.0)] {
            let out = search(&mut searcher, s, t, Mode::CostmapGuided { cost, alpha, costs: &costs, step_costs: &sc }).unwrap();
            prop_assert_eq!(out.found, exact.found);
            if out.found {
                validate_path(&grid, &out.path, s, t).unwrap();
                prop_assert_eq!(sc.path_cost(&costs, w, &out.path), Some(out.cost));
                prop_assert!((out.cost - exact.cost).abs() <= 1e-9 * exact.cost.max(1.0),
                    "C {} alpha {}: {} vs optimum {}", cost[0], alpha, out.cost, exact.cost);
            }
        }
    }

    /// The cost-aware shortening of guided costmap paths: a valid path between the same ends,
    /// never costlier than the search's path, never cheaper than the optimum, deterministic,
    /// and an optimal path comes back as it is.
    #[test]
    fn shortened_cost_is_never_above_the_search_cost(
        w in 3u32..40, h in 3u32..40, seed in any::<u64>(), gseed in any::<u64>(), a in any::<u64>(), b in any::<u64>(),
        alpha in 0.0f64..=1.0,
    ) {
        let costs = random_costs(w, h, seed);
        let sc = StepCosts::ros_default(false);
        let grid = sc.passable_grid(w, h, &costs).unwrap();
        let free: Vec<Cell> = (0..w * h).map(|i| Cell::new(i % w, i / w)).filter(|&c| grid.is_free(c)).collect();
        prop_assume!(!free.is_empty());
        let (s, t) = (pick(&free, a), pick(&free, b));
        let mut rng = SplitMix64::new(gseed);
        let guidance: Vec<f32> = (0..grid.len()).map(|_| (0.02 + 0.98 * rng.next_f64()) as f32).collect();
        let mut searcher = Searcher::new(&grid);
        let mode = Mode::CostmapGuided { cost: &guidance, alpha, costs: &costs, step_costs: &sc };
        let out = search(&mut searcher, s, t, mode).unwrap();
        prop_assume!(out.found);
        let exact = search(&mut searcher, s, t, Mode::CostmapAStar { costs: &costs, step_costs: &sc }).unwrap();
        let r = shorten_after(&grid, &mode, &out.path, DEFAULT_WINDOW);
        validate_path(&grid, &r.path, s, t).unwrap();
        prop_assert_eq!(r.cost_before.to_bits(), out.cost.to_bits());
        prop_assert!(r.cost <= out.cost, "shortened {} > search {}", r.cost, out.cost);
        prop_assert!(r.cost >= exact.cost - 1e-9 * exact.cost.max(1.0), "{} < optimum {}", r.cost, exact.cost);
        prop_assert_eq!(sc.path_cost(&costs, w, &r.path), Some(r.cost));
        prop_assert_eq!(&shorten_on_costmap(&grid, &costs, &sc, &out.path, DEFAULT_WINDOW, DEFAULT_PASSES), &r);
        let same = shorten_on_costmap(&grid, &costs, &sc, &exact.path, DEFAULT_WINDOW, DEFAULT_PASSES);
        prop_assert_eq!(same.cost.to_bits(), exact.cost.to_bits());
    }
}

/// Beside a wall the octile-shortest shortcut runs along it; the cost-aware pass keeps the path
/// that keeps clear of it when that costs less, where the binary pass would straighten it.
#[test]
fn a_shortcut_along_a_wall_is_not_taken_when_it_costs_more() {
    // 12 × 5: row 0 costs 200 (beside a wall), rows 1..=4 free. The path dips from (0, 0) to row
    // 2 and back up to (11, 0): longer than the straight row 0, cheaper than it.
    let (w, h) = (12u32, 5u32);
    let costs: Vec<u8> = (0..w * h)
        .map(|i| if i / w == 0 { 200 } else { 0 })
        .collect();
    let sc = StepCosts::ros_default(false);
    let grid = sc.passable_grid(w, h, &costs).unwrap();
    let at = |c: u32, r: u32| r * w + c;
    let mut path = vec![at(0, 0), at(1, 1), at(2, 2)];
    path.extend((3..9).map(|c| at(c, 2)));
    path.extend([at(9, 2), at(10, 1), at(11, 0)]);
    let before = sc.path_cost(&costs, w, &path).unwrap();
    let straight: Vec<u32> = (0..w).map(|c| at(c, 0)).collect();
    assert!(sc.path_cost(&costs, w, &straight).unwrap() > before);
    let r = shorten_on_costmap(&grid, &costs, &sc, &path, DEFAULT_WINDOW, DEFAULT_PASSES);
    validate_path(&grid, &r.path, Cell::new(0, 0), Cell::new(11, 0)).unwrap();
    assert!(r.cost <= before);
    assert!(
        r.path
            .iter()
            .all(|&i| i / w != 0 || i == at(0, 0) || i == at(11, 0)),
        "{:?}",
        r.path
    );
    // The binary pass straightens it along the wall.
    let b = vitastar_core::path::shorten::shorten(&grid, &path, DEFAULT_WINDOW, DEFAULT_PASSES);
    assert_eq!(b.path, straight);
}
