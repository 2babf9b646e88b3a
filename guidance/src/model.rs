//! Loading a guidance model, caching one optimised plan per map size, running it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use tract::prelude::*;
use tract_linalg::multithread::{Executor, multithread_tract_scope};
use vitastar_core::features::build_input;
use vitastar_core::{Cell, Grid};

use crate::downsample::Downsample;
use crate::manifest::Manifest;
use crate::{GuidanceError, chain};

/// Smallest guidance value returned (one step of the cost grid, `vitastar_core::cost`).
pub const MIN_COST: f32 = vitastar_core::cost::MIN;
/// Largest guidance value returned.
pub const MAX_COST: f32 = vitastar_core::cost::MAX;

/// Where the model runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Device {
    /// tract's CPU runtime.
    #[default]
    Cpu,
    /// tract's CUDA runtime (needs the `cuda` cargo feature and a CUDA driver at run time).
    Cuda,
}

impl Device {
    fn runtime_name(self) -> &'static str {
        match self {
            Device::Cpu => "cpu",
            Device::Cuda => "cuda",
        }
    }
}

/// How a model is run.
#[derive(Clone, Debug)]
pub struct GuidanceOptions {
    /// Threads for tract's matrix kernels (1 = the calling thread only). Default 1.
    pub threads: usize,
    /// Runtime to prepare plans for. Default [`Device::Cpu`].
    pub device: Device,
    /// Most map sizes whose plans are kept (the oldest is dropped beyond). Default 8.
    pub max_cached_sizes: usize,
    /// Resolution of the network's input ([`Downsample`]): with factor `k > 1` the network
    /// runs on the map coarsened `k` times per side (`Grid::coarsen`: a coarse cell is free
    /// when its whole `k × k` block is), start and goal in their coarse cells, and each map
    /// cell takes the guidance of its coarse cell. Default `Factor(1)`: full resolution.
    pub downsample: Downsample,
}

impl Default for GuidanceOptions {
    fn default() -> Self {
        Self {
            threads: 1,
            device: Device::Cpu,
            max_cached_sizes: 8,
            downsample: Downsample::Factor(1),
        }
    }
}

/// Timings of one inference.
#[derive(Clone, Copy, Debug, Default)]
pub struct InferStats {
    /// Building the input tensor (features + padding).
    pub features: Duration,
    /// Specialising and optimising the plan for this size (zero when it was cached).
    pub prepare: Duration,
    /// Running the network.
    pub run: Duration,
    /// Cropping, checking and clamping the output.
    pub output: Duration,
    /// Everything above.
    pub total: Duration,
    /// Padded input size given to the network (width, height).
    pub padded: (u32, u32),
    /// The downsampling factor used (1: full resolution).
    pub downsample: u32,
}

struct Plans {
    map: HashMap<(u32, u32), (u64, Runnable)>,
    tick: u64,
}

/// A loaded guidance model. Cheap to share between threads (`Send + Sync`); queries on
/// different map sizes each build their own plan once.
pub struct GuidanceModel {
    manifest: Manifest,
    origin: String,
    /// Decluttered model with input `(1, C, m*h, m*w)`, symbols `h`, `w`.
    symbolic: Model,
    plans: Mutex<Plans>,
    executor: Executor,
    runtime: Runtime,
    opts: GuidanceOptions,
}

/// The manifest path that goes with a model file: `<dir>/<stem>.json`.
pub fn manifest_path(model: &Path) -> PathBuf {
    model.with_extension("json")
}

impl GuidanceModel {
    /// Loads `path` (an `.onnx` file) and its manifest [`manifest_path`]`(path)`.
    pub fn load(path: &Path, opts: &GuidanceOptions) -> Result<Self, GuidanceError> {
        let bytes = std::fs::read(path).map_err(|source| GuidanceError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mpath = manifest_path(path);
        let text = std::fs::read_to_string(&mpath).map_err(|source| GuidanceError::Io {
            path: mpath.clone(),
            source,
        })?;
        let manifest = Manifest::from_json(&text).map_err(|reason| GuidanceError::Manifest {
            path: mpath.display().to_string(),
            reason,
        })?;
        Self::build(&bytes, manifest, path.display().to_string(), opts)
    }

    /// Builds a model from the bytes of an ONNX file and the JSON text of its manifest.
    pub fn from_bytes(
        onnx: &[u8],
        manifest_json: &str,
        opts: &GuidanceOptions,
    ) -> Result<Self, GuidanceError> {
        let manifest =
            Manifest::from_json(manifest_json).map_err(|reason| GuidanceError::Manifest {
                path: "<bytes>".into(),
                reason,
            })?;
        Self::build(onnx, manifest, "<bytes>".into(), opts)
    }

    /// Builds a model from ONNX bytes and an already parsed manifest.
    pub fn from_parts(
        onnx: &[u8],
        manifest: Manifest,
        opts: &GuidanceOptions,
    ) -> Result<Self, GuidanceError> {
        Self::build(onnx, manifest, "<bytes>".into(), opts)
    }

    fn build(
        bytes: &[u8],
        manifest: Manifest,
        origin: String,
        opts: &GuidanceOptions,
    ) -> Result<Self, GuidanceError> {
        if opts.threads == 0 || opts.threads > 256 {
            return Err(GuidanceError::BadOption(format!(
                "threads must be in 1..=256, got {}",
                opts.threads
            )));
        }
        if opts.max_cached_sizes == 0 {
            return Err(GuidanceError::BadOption(
                "max_cached_sizes must be at least 1".into(),
            ));
        }
        let runtime = runtime_for(opts.device)?;
        let mismatch = |reason: String| GuidanceError::Mismatch {
            origin: origin.clone(),
            reason,
        };
        let t0 = Instant::now();
        let onnx = tract::onnx().map_err(|e| GuidanceError::Inference {
            stage: "onnx loader",
            reason: chain(e),
        })?;
        let mut im = onnx
            .load_buffer(bytes)
            .map_err(|e| GuidanceError::Corrupt {
                origin: origin.clone(),
                reason: chain(e),
            })?;
        let (ni, no) = (count(im.input_count())?, count(im.output_count())?);
        if ni != 1 || no != 1 {
            return Err(mismatch(format!(
                "a guidance model has exactly 1 input and 1 output, this one has {ni} and {no}"
            )));
        }
        let input_name = im.input_name(0).map_err(|e| mismatch(chain(e)))?;
        if input_name != manifest.input_name {
            return Err(mismatch(format!(
                "input is named {input_name:?}, the manifest says {:?}",
                manifest.input_name
            )));
        }
        // The declared input, e.g. "1,3,H,W,f32": check rank, type and channels before
        // replacing the spatial dims with our multiples.
        let declared = im
            .input_fact(0)
            .map_err(|e| mismatch(chain(e)))?
            .to_string();
        check_declared_input(&declared, manifest.in_channels()).map_err(mismatch)?;
        let m = manifest.size_multiple;
        let spec = format!("1,{},{m}*h,{m}*w,f32", manifest.in_channels());
        im.set_input_fact(0, spec.as_str())
            .map_err(|e| mismatch(chain(e)))?;
        let symbolic = im.into_model().map_err(|e| {
            mismatch(format!(
                "the graph does not type-check with input {spec} (h, w symbolic): {}",
                chain(e)
            ))
        })?;
        check_output(&symbolic, m).map_err(mismatch)?;
        tracing::debug!(
            model = %origin,
            kind = %manifest.kind,
            ms = t0.elapsed().as_secs_f64() * 1e3,
            "guidance model loaded and decluttered"
        );
        let executor = if opts.threads == 1 {
            Executor::SingleThread
        } else {
            Executor::multithread_with_name(opts.threads, "vitastar-guidance")
        };
        Ok(Self {
            manifest,
            origin,
            symbolic,
            plans: Mutex::new(Plans {
                map: HashMap::new(),
                tick: 0,
            }),
            executor,
            runtime,
            opts: opts.clone(),
        })
    }

    /// The model kind from the manifest (`"vit"`, `"cnn"`).
    pub fn kind(&self) -> &str {
        &self.manifest.kind
    }

    /// The manifest the model was checked against.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// The options the model was loaded with.
    pub fn options(&self) -> &GuidanceOptions {
        &self.opts
    }

    /// Padded size (width, height) the network sees for a `width`×`height` map, or the error
    /// for a map over the positional bound.
    pub fn padded_size(&self, width: u32, height: u32) -> Result<(u32, u32), GuidanceError> {
        let m = self.manifest.size_multiple;
        let pw = width.div_ceil(m) * m;
        let ph = height.div_ceil(m) * m;
        let (max_w, max_h) = self.manifest.bounds();
        if pw > max_w || ph > max_h {
            return Err(GuidanceError::MapTooLarge {
                width,
                height,
                padded_width: pw,
                padded_height: ph,
                max_width: max_w,
                max_height: max_h,
            });
        }
        Ok((pw, ph))
    }

    /// Number of map sizes with a cached plan.
    pub fn cached_sizes(&self) -> usize {
        self.plans.lock().map(|p| p.map.len()).unwrap_or(0)
    }

    /// Builds (or finds) the plan for a map size ahead of the first query on it.
    /// With [`GuidanceOptions::downsample`] `k`, the plan of the coarsened map's size.
    pub fn prepare(&self, width: u32, height: u32) -> Result<Duration, GuidanceError> {
        let k = self.opts.downsample.factor(width, height);
        let padded = self.padded_size(width.div_ceil(k), height.div_ceil(k))?;
        self.plan(padded).map(|(_, d)| d)
    }

    fn plan(&self, (pw, ph): (u32, u32)) -> Result<(Runnable, Duration), GuidanceError> {
        {
            let mut plans = self.plans.lock().unwrap_or_else(|p| p.into_inner());
            plans.tick += 1;
            let tick = plans.tick;
            if let Some((used, r)) = plans.map.get_mut(&(pw, ph)) {
                *used = tick;
                return Ok((r.clone(), Duration::ZERO));
            }
        }
        // Build outside the lock: another size may be queried meanwhile.
        let t0 = Instant::now();
        let m = self.manifest.size_multiple as i64;
        fn fail(e: impl std::fmt::Display) -> GuidanceError {
            GuidanceError::Inference {
                stage: "specialising the plan",
                reason: chain(e),
            }
        }
        let runnable = multithread_tract_scope(
            self.executor.clone(),
            || -> Result<Runnable, GuidanceError> {
                let mut model = self.symbolic.clone();
                model
                    .transform(
                        SetSymbols::new()
                            .value("h", ph as i64 / m)
                            .value("w", pw as i64 / m),
                    )
                    .map_err(fail)?;
                self.runtime.prepare(model).map_err(fail)
            },
        )?;
        let took = t0.elapsed();
        tracing::debug!(
            model = %self.origin,
            width = pw,
            height = ph,
            ms = took.as_secs_f64() * 1e3,
            "guidance plan optimised"
        );
        let mut plans = self.plans.lock().unwrap_or_else(|p| p.into_inner());
        plans.tick += 1;
        let tick = plans.tick;
        if plans.map.len() >= self.opts.max_cached_sizes
            && !plans.map.contains_key(&(pw, ph))
            && let Some(oldest) = plans
                .map
                .iter()
                .min_by_key(|(_, (t, _))| *t)
                .map(|(k, _)| *k)
        {
            plans.map.remove(&oldest);
        }
        plans.map.insert((pw, ph), (tick, runnable.clone()));
        Ok((runnable, took))
    }

    /// The padded input tensor `(1, C, ph, pw)` (row-major) the network gets for a query, and
    /// its padded size (width, height). What [`Self::infer`] feeds to the network.
    pub fn input_tensor(
        &self,
        grid: &Grid,
        start: Cell,
        goal: Cell,
    ) -> Result<(Vec<f32>, (u32, u32)), GuidanceError> {
        check_endpoints(grid, start, goal)?;
        let (pw, ph) = self.padded_size(grid.width, grid.height)?;
        let spec = self
            .manifest
            .spec()
            .map_err(|reason| GuidanceError::Manifest {
                path: self.origin.clone(),
                reason,
            })?;
        let input =
            build_input(spec, grid, start, goal, self.manifest.size_multiple).map_err(|e| {
                GuidanceError::Inference {
                    stage: "building the input features",
                    reason: e.to_string(),
                }
            })?;
        debug_assert_eq!((input.width, input.height), (pw, ph));
        Ok((input.data, (pw, ph)))
    }

    /// The guidance cost map for one query: `grid.width * grid.height` values in image order,
    /// each in (0, 1).
    pub fn infer(&self, grid: &Grid, start: Cell, goal: Cell) -> Result<Vec<f32>, GuidanceError> {
        self.infer_with_stats(grid, start, goal).map(|(c, _)| c)
    }

    /// [`Self::infer`] with a breakdown of where the time went.
    pub fn infer_with_stats(
        &self,
        grid: &Grid,
        start: Cell,
        goal: Cell,
    ) -> Result<(Vec<f32>, InferStats), GuidanceError> {
        self.infer_into(grid, start, goal, vitastar_core::cost::snap)
    }

    /// The guidance as cost-grid steps (`vitastar_core::cost::to_u16`: step k is the value
    /// `from_u16(k)` that [`Self::infer`] returns for the cell), the form it travels in. It
    /// saves a pass over the map and a buffer of `4·w·h` bytes where only the steps are needed.
    pub fn infer_steps_with_stats(
        &self,
        grid: &Grid,
        start: Cell,
        goal: Cell,
    ) -> Result<(Vec<u16>, InferStats), GuidanceError> {
        self.infer_into(grid, start, goal, vitastar_core::cost::to_u16)
    }

    /// Runs the model and maps each (finite) output value of the map's cells through `out`.
    fn infer_into<T: Copy>(
        &self,
        grid: &Grid,
        start: Cell,
        goal: Cell,
        out: impl Fn(f32) -> T,
    ) -> Result<(Vec<T>, InferStats), GuidanceError> {
        let t0 = Instant::now();
        let (w, h) = (grid.width, grid.height);
        let k = self.opts.downsample.factor(w, h);
        let coarse;
        let (net_grid, net_start, net_goal) = if k == 1 {
            (grid, start, goal)
        } else {
            check_endpoints(grid, start, goal)?;
            coarse = grid.coarsen(k);
            let down = |c: Cell| Cell::new(c.col / k, c.row / k);
            (&coarse, down(start), down(goal))
        };
        let (nw, nh) = (net_grid.width, net_grid.height);
        let (input, (pw, ph)) = self.input_tensor(net_grid, net_start, net_goal)?;
        let t_feat = t0.elapsed();
        let (plan, prepare) = self.plan((pw, ph))?;
        let t1 = Instant::now();
        let result = self.execute(&plan, input, pw, ph)?;
        let run = t1.elapsed();
        let t2 = Instant::now();
        let values = result
            .as_slice::<f32>()
            .map_err(|e| GuidanceError::Inference {
                stage: "reading the output",
                reason: chain(e),
            })?;
        let mut cost = Vec::with_capacity(w as usize * h as usize);
        for r in 0..nh as usize {
            let row = &values[r * pw as usize..r * pw as usize + nw as usize];
            // Checked a row at a time without early exits, so that the check and the mapping
            // vectorise; the bad cell is looked for only when there is one.
            if !row.iter().fold(true, |ok, v| ok & v.is_finite()) {
                let c = row.iter().position(|v| !v.is_finite()).unwrap_or(0);
                return Err(GuidanceError::NonFinite {
                    index: r * nw as usize + c,
                    col: c as u32,
                    row: r as u32,
                    value: row[c],
                });
            }
            if k == 1 {
                cost.extend(row.iter().map(|&v| out(v)));
            }
        }
        if k > 1 {
            let k = k as usize;
            let mut line = Vec::with_capacity(w as usize);
            for r in 0..h as usize {
                if r % k == 0 {
                    line.clear();
                    let row = &values[(r / k) * pw as usize..];
                    line.extend((0..w as usize).map(|c| out(row[c / k])));
                }
                cost.extend_from_slice(&line);
            }
        }
        let output = t2.elapsed();
        Ok((
            cost,
            InferStats {
                features: t_feat,
                prepare,
                run,
                output,
                total: t0.elapsed(),
                padded: (pw, ph),
                downsample: k,
            },
        ))
    }
}

impl GuidanceModel {
    /// Runs the network on a padded input `(1, C, ph, pw)` and returns its raw output
    /// `(1, 1, ph, pw)` (no cropping, clamping or checks of the values). For parity benchmarks.
    #[doc(hidden)]
    pub fn run_padded(&self, input: Vec<f32>, pw: u32, ph: u32) -> Result<Vec<f32>, GuidanceError> {
        let (plan, _) = self.plan((pw, ph))?;
        let out = self.execute(&plan, input, pw, ph)?;
        out.as_slice::<f32>()
            .map(|v| v.to_vec())
            .map_err(|e| GuidanceError::Inference {
                stage: "reading the output",
                reason: chain(e),
            })
    }

    /// Runs `f` with this model's executor. With a thread pool, `f` runs on one of the pool's
    /// own threads: the caller waits, idle, instead of competing for a core with the pool's
    /// workers (which spin for a while between matrix products, while the single-threaded
    /// operators of the graph run).
    fn in_pool<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match &self.executor {
            Executor::MultiThread(pool) => {
                let exec = self.executor.clone();
                pool.install(move || multithread_tract_scope(exec, f))
            }
            _ => multithread_tract_scope(self.executor.clone(), f),
        }
    }

    fn execute(
        &self,
        plan: &Runnable,
        input: Vec<f32>,
        pw: u32,
        ph: u32,
    ) -> Result<Tensor, GuidanceError> {
        let shape = [
            1usize,
            self.manifest.in_channels(),
            ph as usize,
            pw as usize,
        ];
        if input.len() != shape.iter().product::<usize>() {
            return Err(GuidanceError::Inference {
                stage: "building the input tensor",
                reason: format!("{} values for an input of shape {shape:?}", input.len()),
            });
        }
        let tensor = Tensor::from_slice(&shape, &input).map_err(|e| GuidanceError::Inference {
            stage: "building the input tensor",
            reason: chain(e),
        })?;
        drop(input);
        let mut outputs =
            self.in_pool(|| plan.run([tensor]))
                .map_err(|e| GuidanceError::Inference {
                    stage: "running the network",
                    reason: chain(e),
                })?;
        if outputs.len() != 1 {
            return Err(GuidanceError::Inference {
                stage: "reading the output",
                reason: format!("the network returned {} outputs, expected 1", outputs.len()),
            });
        }
        let out = outputs.pop().expect("one output");
        let oshape = out.shape().map_err(|e| GuidanceError::Inference {
            stage: "reading the output",
            reason: chain(e),
        })?;
        if oshape != [1, 1, ph as usize, pw as usize] {
            return Err(GuidanceError::Inference {
                stage: "reading the output",
                reason: format!("output shape {oshape:?}, expected [1, 1, {ph}, {pw}]"),
            });
        }
        Ok(out)
    }
}

fn check_endpoints(grid: &Grid, start: Cell, goal: Cell) -> Result<(), GuidanceError> {
    for (which, c) in [("start", start), ("goal", goal)] {
        if c.col >= grid.width || c.row >= grid.height {
            return Err(GuidanceError::OutsideMap {
                which,
                col: c.col,
                row: c.row,
                width: grid.width,
                height: grid.height,
            });
        }
    }
    Ok(())
}

fn count(r: Result<usize, impl std::fmt::Display>) -> Result<usize, GuidanceError> {
    r.map_err(|e| GuidanceError::Inference {
        stage: "reading the graph",
        reason: chain(e),
    })
}

fn runtime_for(device: Device) -> Result<Runtime, GuidanceError> {
    if device == Device::Cuda && !cfg!(feature = "cuda") {
        return Err(GuidanceError::Device {
            device: "cuda",
            reason: "this build has no CUDA support (rebuild with the `cuda` cargo feature)".into(),
        });
    }
    tract::runtime_for_name(device.runtime_name()).map_err(|e| GuidanceError::Device {
        device: device.runtime_name(),
        reason: chain(e),
    })
}

/// Checks a declared input fact such as `1,3,H,W,f32`.
fn check_declared_input(declared: &str, channels: usize) -> Result<(), String> {
    let parts: Vec<&str> = declared.split(',').collect();
    // An unknown fact prints as an empty or "?" string: nothing to check.
    if parts.len() < 2 {
        return Ok(());
    }
    let (dims, dt) = match parts.last() {
        Some(last)
            if last.chars().all(|c| c.is_ascii_alphanumeric())
                && last.starts_with(['f', 'i', 'u', 'b']) =>
        {
            (&parts[..parts.len() - 1], Some(*last))
        }
        _ => (&parts[..], None),
    };
    if let Some(dt) = dt
        && dt != "f32"
    {
        return Err(format!("input type is {dt}, expected f32"));
    }
    if dims.len() != 4 {
        return Err(format!(
            "input is declared {declared}: expected rank 4 (1, C, H, W)"
        ));
    }
    if let Ok(c) = dims[1].trim().parse::<usize>()
        && c != channels
    {
        return Err(format!(
            "input has {c} channels, the manifest says {channels}"
        ));
    }
    if let Ok(n) = dims[0].trim().parse::<usize>()
        && n != 1
    {
        return Err(format!("input batch is {n}, expected 1 (or symbolic)"));
    }
    Ok(())
}

/// Checks that the output is `(1, 1, m*h, m*w)` f32.
fn check_output(model: &Model, m: u32) -> Result<(), String> {
    let fact = model.output_fact(0).map_err(chain)?;
    let dt = fact.datum_type().map_err(chain)?;
    if dt != DatumType::F32 {
        return Err(format!("output type is {dt:?}, expected F32"));
    }
    let rank = fact.rank().map_err(chain)?;
    if rank != 4 {
        return Err(format!("output is {fact}: expected rank 4 (1, 1, H, W)"));
    }
    // Evaluate the symbolic dims at two sizes and compare with the input size.
    for (h, w) in [(3i64, 5i64), (7, 2)] {
        let mut got = Vec::new();
        for axis in 0..4 {
            let d = fact.dim(axis).map_err(chain)?;
            let v = d
                .eval([("h", h), ("w", w)])
                .and_then(|d| d.to_int64())
                .map_err(|e| {
                    format!(
                        "output dim {axis} ({d}) is not determined by the input size: {}",
                        chain(e)
                    )
                })?;
            got.push(v);
        }
        let want = [1, 1, m as i64 * h, m as i64 * w];
        if got != want {
            return Err(format!(
                "output is {fact}; for an input of {}x{} it would be {got:?}, expected {want:?}",
                m as i64 * h,
                m as i64 * w
            ));
        }
    }
    Ok(())
}
