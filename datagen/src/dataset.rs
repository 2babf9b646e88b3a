//! One dataset file: the maps and problems of one (family, shape, split), generated in parallel
//! and written as `.npz`. See `datagen/README.md` for the exact on-disk format.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use vitastar_core::Grid;

use crate::error::DataError;
use crate::maps::Family;
use crate::npy::Array;
use crate::problems::{self, Problem, ProblemSpec, StartRule};
use crate::rng::{Rng, stream_seed};
use crate::shape::Shape;

/// Attempts per map before giving up (a rejected map is redrawn from the same stream).
pub const MAX_ATTEMPTS: u32 = 500;

/// A dataset split. Each has its own seed stream, so the splits never share a map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Split {
    Train,
    Val,
    Test,
}

impl Split {
    pub const ALL: [Split; 3] = [Split::Train, Split::Val, Split::Test];

    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }

    /// The word folded into the seed stream of the split's maps.
    pub fn tag(self) -> u64 {
        match self {
            Split::Train => 0x0074_7261_696E, // "train"
            Split::Val => 0x0076_616C,        // "val"
            Split::Test => 0x7465_7374,       // "test"
        }
    }
}

/// What to generate for one file.
#[derive(Clone, Copy, Debug)]
pub struct SetSpec {
    pub family: Family,
    pub shape: Shape,
    pub split: Split,
    pub maps: usize,
    pub problems: ProblemSpec,
    pub seed: u64,
}

impl SetSpec {
    /// `<family>_<shape>_<split>.npz` with the shape as [`Shape::label`] writes it, e.g.
    /// `forest_032_train.npz`, `warehouse_064x192_val.npz`.
    pub fn file_name(&self) -> String {
        format!(
            "{}_{}_{}.npz",
            self.family.name(),
            self.shape.label(),
            self.split.name()
        )
    }

    /// The seed stream of map `index`.
    pub fn map_seed(&self, index: usize) -> u64 {
        stream_seed(
            self.seed,
            &[
                self.split.tag(),
                self.family.id(),
                self.shape.seed_word(),
                index as u64,
            ],
        )
    }
}

/// One generated map with its problems.
#[derive(Clone, Debug, PartialEq)]
pub struct MapRecord {
    pub seed: u64,
    /// Draws needed (1 = the first map drawn was usable).
    pub attempts: u32,
    pub grid: Grid,
    /// Metres per cell (the sites families; none for the classic ones).
    pub resolution: Option<f64>,
    pub problems: Vec<Problem>,
}

/// Generates map `index` of a set: deterministic in `(spec, index)` only.
pub fn generate_map(spec: &SetSpec, index: usize) -> Result<MapRecord, DataError> {
    let seed = spec.map_seed(index);
    let mut rng = Rng::new(seed);
    for attempt in 1..=MAX_ATTEMPTS {
        let (canvas, resolution) = spec.family.generate(spec.shape, &mut rng);
        if (canvas.width, canvas.height) != (spec.shape.width, spec.shape.height) {
            return Err(DataError::Inconsistent(format!(
                "{} drew a {}x{} map for shape {}",
                spec.family, canvas.height, canvas.width, spec.shape
            )));
        }
        let grid = Grid::from_free(spec.shape.width, spec.shape.height, canvas.cells)
            .map_err(|e| DataError::BadParameter(e.to_string()))?;
        if let Some(problems) = problems::sample(&grid, &spec.problems, &mut rng)? {
            return Ok(MapRecord {
                seed,
                attempts: attempt,
                grid,
                resolution,
                problems,
            });
        }
    }
    Err(DataError::Degenerate {
        family: spec.family.name(),
        shape: spec.shape,
        attempts: MAX_ATTEMPTS,
        seed,
    })
}

/// Generates all maps of a set on `threads` threads (the result does not depend on it).
pub fn generate_set(spec: &SetSpec, threads: usize) -> Result<Vec<MapRecord>, DataError> {
    spec.shape.check()?;
    if spec.family.square_only() && !spec.shape.is_square() {
        return Err(DataError::BadParameter(format!(
            "family {} draws square maps only, not {}",
            spec.family, spec.shape
        )));
    }
    if !(spec.problems.corner_frac > 0.0 && spec.problems.corner_frac <= 0.5) {
        return Err(DataError::BadParameter(format!(
            "corner fraction must be in (0, 0.5], got {}",
            spec.problems.corner_frac
        )));
    }
    if !(0.0..=1.0).contains(&spec.problems.min_component_frac) {
        return Err(DataError::BadParameter(format!(
            "minimum component fraction must be in [0, 1], got {}",
            spec.problems.min_component_frac
        )));
    }
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<MapRecord, DataError>>>> =
        Mutex::new((0..spec.maps).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1).min(spec.maps.max(1)) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= spec.maps {
                        break;
                    }
                    let r = generate_map(spec, i);
                    let failed = r.is_err();
                    results.lock().unwrap()[i] = Some(r);
                    if failed {
                        // Stop handing out work; the first error is reported below.
                        next.store(spec.maps, Ordering::Relaxed);
                        break;
                    }
                }
            });
        }
    });
    let results = results.into_inner().unwrap();
    if let Some(err) = results.iter().position(|r| matches!(r, Some(Err(_)))) {
        let mut results = results;
        return Err(results.swap_remove(err).unwrap().unwrap_err());
    }
    results
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            r.ok_or_else(|| DataError::Inconsistent(format!("map {i} was never generated")))
        })
        .map(|r| r.and_then(|x| x))
        .collect()
}

/// Summary figures of a set (printed and written to the manifest).
#[derive(Clone, Debug, serde::Serialize)]
pub struct SetStats {
    pub maps: usize,
    pub problems: usize,
    pub mean_free_fraction: f64,
    pub min_free_fraction: f64,
    pub max_free_fraction: f64,
    pub mean_opt_dist: f64,
    pub mean_astar_expansions: f64,
    pub mean_attempts: f64,
    /// Mean, smallest and largest metres per cell over the maps (the sites families only).
    pub mean_resolution: Option<f64>,
    pub min_resolution: Option<f64>,
    pub max_resolution: Option<f64>,
}

pub fn stats(records: &[MapRecord]) -> SetStats {
    let ff: Vec<f64> = records
        .iter()
        .map(|r| r.grid.count_free() as f64 / r.grid.len() as f64)
        .collect();
    let probs: Vec<&Problem> = records.iter().flat_map(|r| &r.problems).collect();
    let res: Vec<f64> = records.iter().filter_map(|r| r.resolution).collect();
    let some = |v: f64| (!res.is_empty()).then_some(v);
    let n = probs.len().max(1) as f64;
    SetStats {
        maps: records.len(),
        problems: probs.len(),
        mean_free_fraction: ff.iter().sum::<f64>() / ff.len().max(1) as f64,
        min_free_fraction: ff.iter().copied().fold(f64::INFINITY, f64::min),
        max_free_fraction: ff.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        mean_opt_dist: probs.iter().map(|p| p.opt_dist).sum::<f64>() / n,
        mean_astar_expansions: probs.iter().map(|p| p.astar_expansions as f64).sum::<f64>() / n,
        mean_attempts: records.iter().map(|r| r.attempts as f64).sum::<f64>()
            / records.len().max(1) as f64,
        mean_resolution: some(res.iter().sum::<f64>() / res.len().max(1) as f64),
        min_resolution: some(res.iter().copied().fold(f64::INFINITY, f64::min)),
        max_resolution: some(res.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
    }
}

/// The arrays of a set, one row per problem, in the order documented in the README.
pub fn arrays(spec: &SetSpec, records: &[MapRecord]) -> Vec<(&'static str, Array)> {
    let (h, w) = (spec.shape.height as usize, spec.shape.width as usize);
    let n: usize = records.iter().map(|r| r.problems.len()).sum();
    let mut maps = Vec::with_capacity(n * h * w);
    let mut path_maps = vec![0u8; n * h * w];
    let mut starts = Vec::with_capacity(2 * n);
    let mut goals = Vec::with_capacity(2 * n);
    let mut opt_dist = Vec::with_capacity(n);
    let mut max_dist = Vec::with_capacity(n);
    let mut steps = Vec::with_capacity(2 * n);
    let mut path_len = Vec::with_capacity(n);
    let mut astar = Vec::with_capacity(n);
    let mut map_id = Vec::with_capacity(n);
    let mut band = Vec::with_capacity(n);
    let mut map_seed = Vec::with_capacity(n);
    let mut resolution = Vec::with_capacity(n);
    let mut row = 0;
    for (m, rec) in records.iter().enumerate() {
        for p in &rec.problems {
            maps.extend_from_slice(rec.grid.free_cells());
            for &c in &p.path {
                path_maps[row * h * w + c as usize] = 1;
            }
            starts.extend_from_slice(&[p.start.col as i32, p.start.row as i32]);
            goals.extend_from_slice(&[p.goal.col as i32, p.goal.row as i32]);
            opt_dist.push(p.opt_dist);
            max_dist.push(p.max_dist);
            steps.extend_from_slice(&[p.straight as i32, p.diagonal as i32]);
            path_len.push(p.path.len() as i32);
            astar.push(p.astar_expansions as i32);
            map_id.push(m as i32);
            band.push(p.band);
            map_seed.push(rec.seed);
            resolution.push(rec.resolution.unwrap_or(f64::NAN));
            row += 1;
        }
    }
    vec![
        ("maps", Array::from_u8(vec![n, h, w], maps)),
        ("starts", Array::from_i32(vec![n, 2], &starts)),
        ("goals", Array::from_i32(vec![n, 2], &goals)),
        ("opt_dist", Array::from_f64(vec![n], &opt_dist)),
        ("path_maps", Array::from_u8(vec![n, h, w], path_maps)),
        ("opt_steps", Array::from_i32(vec![n, 2], &steps)),
        ("path_len", Array::from_i32(vec![n], &path_len)),
        ("astar_expansions", Array::from_i32(vec![n], &astar)),
        ("max_dist", Array::from_f64(vec![n], &max_dist)),
        ("band", Array::from_u8(vec![n], band)),
        ("map_id", Array::from_i32(vec![n], &map_id)),
        ("map_seed", Array::from_u64(vec![n], &map_seed)),
        ("resolution", Array::from_f64(vec![n], &resolution)),
    ]
}

/// The default start rule of a split: training draws `train_per_map` problems in random bands,
/// validation and test draw `eval_per_band` per band.
pub fn start_rule(split: Split, train_per_map: usize, eval_per_band: usize) -> StartRule {
    match split {
        Split::Train => StartRule::RandomBand {
            count: train_per_map,
        },
        Split::Val | Split::Test => StartRule::PerBand {
            per_band: eval_per_band,
        },
    }
}
