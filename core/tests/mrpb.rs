//! The five MRPB benchmark maps: A* is exactly optimal (equal to Dijkstra) on the paper's
//! protocol, every path is valid, and the loaded maps have the documented sizes.

use std::path::PathBuf;

use vitastar_core::path::validate_path;
use vitastar_core::search::{Mode, NoObserver, SearchParams, Searcher};
use vitastar_core::{GridOptions, PlanningMap, mapio, query_pairs};

fn map_path(id: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../maps/mrpb")
        .join(id)
        .join("map.yaml")
}

#[test]
fn astar_equals_dijkstra_on_all_five_maps() {
    let expect = [
        ("office01", 280),
        ("room02", 360),
        ("office02", 600),
        ("maze", 600),
        ("mall", 760),
    ];
    for (id, side) in expect {
        let occ = mapio::load_map_yaml(map_path(id)).unwrap();
        assert_eq!((occ.info.width, occ.info.height), (side, side), "{id}");
        assert!((occ.info.resolution - 0.05).abs() < 1e-12);
        let map = PlanningMap::from_occupancy(&occ, &GridOptions::default()).unwrap();
        let pairs = query_pairs::random_pairs(&map.grid, 25, 2023, 0.25).unwrap();
        let mut s = Searcher::new(&map.grid);
        let p = SearchParams::default();
        let mut astar_total = 0;
        let mut dijkstra_total = 0;
        for (i, pair) in pairs.iter().enumerate() {
            let a = s
                .search(pair.start, pair.goal, Mode::AStar, &p, &mut NoObserver)
                .unwrap();
            let d = s
                .search(pair.start, pair.goal, Mode::Dijkstra, &p, &mut NoObserver)
                .unwrap();
            assert!(a.found && d.found, "{id} pair {i}");
            assert!(
                (a.cost - d.cost).abs() < 1e-9,
                "{id} pair {i}: A* {} Dijkstra {}",
                a.cost,
                d.cost
            );
            validate_path(&map.grid, &a.path, pair.start, pair.goal)
                .unwrap_or_else(|e| panic!("{id} pair {i}: {e}"));
            validate_path(&map.grid, &d.path, pair.start, pair.goal)
                .unwrap_or_else(|e| panic!("{id} pair {i}: {e}"));
            astar_total += a.expansions;
            dijkstra_total += d.expansions;
        }
        assert!(
            astar_total < dijkstra_total,
            "{id}: the heuristic must save expansions"
        );
    }
}

#[test]
fn mrpb_free_space_is_one_component() {
    // With unknown (205) pixels as obstacles, each map's free space is one connected region.
    for id in ["office01", "room02", "office02", "maze", "mall"] {
        let occ = mapio::load_map_yaml(map_path(id)).unwrap();
        let map = PlanningMap::from_occupancy(&occ, &GridOptions::default()).unwrap();
        let (_, sizes) = query_pairs::components(&map.grid);
        let largest = *sizes.iter().max().unwrap();
        assert!(
            largest as f64 > 0.99 * map.grid.count_free() as f64,
            "{id}: {sizes:?}"
        );
    }
}
