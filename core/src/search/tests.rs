//! Unit tests of the searcher: reuse across queries and generations, guidance in both forms.

use super::*;

/// A searcher reused for many queries (past the wrap of the 8-bit generation, which clears
/// the node states) answers exactly like a fresh one, in every mode.
#[test]
fn guidance_as_steps_is_the_same_search() {
    // Random maps, guidance and queries, one searcher reused across both modes: the steps
    // give the closed set, path, cost and expansions of their values, bit for bit.
    let mut rng = crate::rng::SplitMix64::new(11);
    for size in [(9, 7), (31, 24), (64, 64)] {
        let grid = Grid::from_fn(size.0, size.1, |_| !rng.chance(0.3)).unwrap();
        let cells: Vec<Cell> = (0..grid.len())
            .filter(|&i| grid.free_cells()[i] != 0)
            .map(|i| grid.cell(i))
            .collect();
        let steps: Vec<u16> = (0..grid.len())
            .map(|_| 1 + rng.below(u16::MAX as u64) as u16)
            .collect();
        let values: Vec<f32> = steps.iter().map(|&k| crate::cost::from_u16(k)).collect();
        let mut sr = Searcher::new(&grid);
        for q in 0..20 {
            let s = cells[rng.below(cells.len() as u64) as usize];
            let t = cells[rng.below(cells.len() as u64) as usize];
            let alpha = [DEFAULT_ALPHA, 0.0, 1.0, 0.8][q % 4];
            let p = SearchParams::default();
            let a = sr
                .search(
                    s,
                    t,
                    Mode::GuidedSteps {
                        steps: &steps,
                        alpha,
                    },
                    &p,
                    &mut NoObserver,
                )
                .unwrap();
            let b = sr
                .search(
                    s,
                    t,
                    Mode::Guided {
                        cost: &values,
                        alpha,
                    },
                    &p,
                    &mut NoObserver,
                )
                .unwrap();
            assert_eq!(
                (a.found, &a.path, a.cost.to_bits(), a.expansions, &a.closed),
                (b.found, &b.path, b.cost.to_bits(), b.expansions, &b.closed),
                "{size:?} query {q}"
            );
        }
    }
}

#[test]
fn bad_guidance_steps_are_refused() {
    let grid = Grid::from_fn(5, 4, |_| true).unwrap();
    let mut sr = Searcher::new(&grid);
    let (s, t) = (Cell::new(0, 0), Cell::new(4, 3));
    let p = SearchParams::default();
    let mut steps = vec![7u16; 20];
    steps[13] = 0;
    match sr.search(
        s,
        t,
        Mode::GuidedSteps {
            steps: &steps,
            alpha: 0.5,
        },
        &p,
        &mut NoObserver,
    ) {
        Err(PlanError::GuidanceValue { index: 13, value }) => assert_eq!(value, 0.0),
        other => panic!("expected a bad guidance value at 13, got {other:?}"),
    }
    match sr.search(
        s,
        t,
        Mode::GuidedSteps {
            steps: &steps[..19],
            alpha: 0.5,
        },
        &p,
        &mut NoObserver,
    ) {
        Err(PlanError::GuidanceSize {
            expected: 20,
            actual: 19,
        }) => {}
        other => panic!("expected a size error, got {other:?}"),
    }
    steps[13] = 1;
    match sr.search(
        s,
        t,
        Mode::GuidedSteps {
            steps: &steps,
            alpha: 1.5,
        },
        &p,
        &mut NoObserver,
    ) {
        Err(PlanError::BadParameter(m)) => assert_eq!(m, "alpha must be in [0, 1], got 1.5"),
        other => panic!("expected a bad alpha, got {other:?}"),
    }
    assert!(
        sr.search(
            s,
            t,
            Mode::GuidedSteps {
                steps: &steps,
                alpha: 0.5
            },
            &p,
            &mut NoObserver
        )
        .unwrap()
        .found
    );
}

#[test]
fn reused_searcher_matches_fresh_searcher() {
    let mut rng = crate::rng::SplitMix64::new(3);
    let grid = Grid::from_fn(23, 17, |_| !rng.chance(0.25)).unwrap();
    let cells: Vec<Cell> = (0..grid.len())
        .filter(|&i| grid.free_cells()[i] != 0)
        .map(|i| grid.cell(i))
        .collect();
    let cost: Vec<f32> = (0..grid.len())
        .map(|_| (0.05 + 0.95 * rng.next_f64()) as f32)
        .collect();
    let mut reused = Searcher::new(&grid);
    for q in 0..3 * MAX_GENERATION as usize {
        let s = cells[rng.below(cells.len() as u64) as usize];
        let t = cells[rng.below(cells.len() as u64) as usize];
        let mode = match q % 3 {
            0 => Mode::AStar,
            1 => Mode::Dijkstra,
            _ => Mode::Guided {
                cost: &cost,
                alpha: DEFAULT_ALPHA,
            },
        };
        let p = SearchParams::default();
        let a = reused.search(s, t, mode, &p, &mut NoObserver).unwrap();
        let b = Searcher::new(&grid)
            .search(s, t, mode, &p, &mut NoObserver)
            .unwrap();
        assert_eq!(
            (a.found, &a.path, a.cost.to_bits(), a.expansions, &a.closed),
            (b.found, &b.path, b.cost.to_bits(), b.expansions, &b.closed),
            "query {q}"
        );
    }
}
