//! Field output for ParaView: two temporal VTKHDF files (ParaView's own HDF5 format, read by VTK's
//! `vtkHDFReader`, ParaView ≥ 5.12 for time steps), written by subdomain 0 from the gathered state, or
//! under MPI by every rank together, each its own rows ([`FieldWriter::open_ranked`], [`FrameRows`]).
//!
//! - `DIR/fields/blocks.vtkhdf`: the zoned blocks as an unstructured grid — one tetrahedron per zone
//!   and, for rigid blocks, one polygon per face. Points are the gridpoints at their current positions.
//!   Point data: `displacement` (m, from the reference position), then the gridpoint columns declared
//!   with `frame = "..."` in `domain::fields` (`velocity` m/s, `temperature` K).
//!   Cell data: `stress` (Pa, tension positive, VTK's symmetric-tensor order xx, yy, zz, xy, yz, xz),
//!   `principal_stress` (Pa, σ1 ≥ σ2 ≥ σ3, tension positive), `block` (block id). Rigid faces carry NaN
//!   stresses (a rigid block has none).
//! - `DIR/fields/joints.vtkhdf`: every sub-contact as a polygon — the part of its face that its area
//!   share stands for (the median-dual cell of its gridpoint among the face's triangles; for rigid faces
//!   the two half-triangles of the centroid fan at the vertex). Its points move with side a's face.
//!   Cell data: `opening` (u_n, m, opening positive), `shear_displacement` (|s|, m), `normal_stress`
//!   (σ_n, Pa, tension positive), `shear_stress` (|τ|, Pa), `damage` (D of eq 2.4, 1 once broken; 0
//!   for Coulomb joints until broken), `state_now`, `state_ever` (failure bits: 1 tension_load,
//!   2 tension_soft, 4 tension_open, 8 slip), `pressure` (Pa), `aperture` (hydraulic, m),
//!   `fluid_temperature` (K) of the sub-contact's flow node (NaN where its joint carries no flow), and
//!   the constant `joint` (definition index), `contact` and `area` (the share, m²).
//!
//! The topology is written once and every frame reuses it (all of VTKHDF's cell and connectivity
//! offsets 0): the candidate set is the whole set of zones and sub-contacts, and state is a field, so
//! cell counts never change between steps (VTK issue 19257). Frames append to resizable datasets and
//! the file is flushed after each. `/granite` (outside `/VTKHDF`, ignored by readers) holds per frame
//! the `step`, `time`, `thermal_time` and `flow_time`; `Steps/Values` is the thermal time (s) in a run
//! with thermal stages (the mechanical time stands still in them between relaxations), else the
//! mechanical time. A restart cuts both files back to the frames at or before its checkpoint's step,
//! so a restarted run's files hold the frames an uninterrupted run writes.

use crate::domain::subdomain::{GlobalState, GridpointFields};
use crate::error::{Error, Result};
use crate::model::geometry::Vec3;
use crate::model::Model;
pub use frames::FrameRows;
use frames::{blocks_fixed, blocks_frame, blocks_layout, joints_fixed, joints_frame, joints_layout};
use hdf5::types::FixedAscii;
use std::ops::Range;
use std::path::{Path, PathBuf};

mod frames;

/// VTK cell types used.
const VTK_TETRA: u8 = 10;
const VTK_POLYGON: u8 = 7;
/// Most rows in one chunk of a per-frame dataset.
const CHUNK_ROWS: usize = 1 << 16;
/// Format of the `/granite` group.
pub const FORMAT: &str = "granite-fields";

/// Values of one array: one row of `lanes` per point or cell.
enum Data {
    F64(Vec<f64>),
    U8(Vec<u8>),
    I32(Vec<i32>),
}

/// One point- or cell-data array of a frame (or, if `fixed`, written once).
struct Array {
    name: &'static str,
    lanes: usize,
    data: Data,
}

/// How one file is laid out: its points (as stencils over the gridpoints), cells and arrays.
struct Layout {
    /// `(gridpoint, weight)` runs, one per point: the point is `Σ w·x_g`.
    stencil_start: Vec<u32>,
    stencil: Vec<(u32, f64)>,
    /// Reference position of each point (for displacement).
    reference: Vec<Vec3>,
    connectivity: Vec<i64>,
    offsets: Vec<i64>,
    types: Vec<u8>,
    /// Cells (`types.len()` until the topology is written and released).
    n_cells: usize,
}

impl Layout {
    fn points(&self) -> usize {
        self.reference.len()
    }
    fn cells(&self) -> usize {
        self.n_cells
    }
    /// Frees what only the file's creation needs: the connectivity and cell types, and the offsets
    /// unless `keep_offsets` (the joints' file finds a polygon's points by them).
    fn release_topology(&mut self, keep_offsets: bool) {
        self.connectivity = Vec::new();
        self.types = Vec::new();
        if !keep_offsets {
            self.offsets = Vec::new();
        }
    }
    /// The current positions of the points in `runs`, from the gridpoints of `gp` (found by global id).
    fn positions(&self, gp: &GridpointFields, runs: &[Range<usize>]) -> Vec<f64> {
        let mut out = Vec::with_capacity(3 * runs.iter().map(|r| r.len()).sum::<usize>());
        let x = |g: u32| frames::at(gp, g).map_or(Vec3::repeat(f64::NAN), |i| gp.x[i]);
        for p in runs.iter().flat_map(|r| r.clone()) {
            let (s, e) = (self.stencil_start[p] as usize, self.stencil_start[p + 1] as usize);
            let q = self.stencil[s..e].iter().fold(Vec3::zeros(), |acc, &(g, w)| acc + w * x(g));
            out.extend_from_slice(&[q.x, q.y, q.z]);
        }
        out
    }
}

/// One open VTKHDF file of the pair.
struct File {
    path: PathBuf,
    file: hdf5::File,
    layout: Layout,
    frames: usize,
}

/// Field files are opened without HDF5's file lock, so that ParaView (or h5py) can read them while the
/// run appends frames, and a reader left open cannot make the run fail; a frame being written may be
/// missing from what such a reader sees (`NSteps` is written last).
fn unlocked() -> hdf5::FileBuilder {
    let mut b = hdf5::File::with_options();
    b.with_fapl(|p| p.file_locking(false));
    b
}

fn h5(path: &Path, e: hdf5::Error) -> Error {
    // One line: the operating system's reason (a full disk) when HDF5's error stack carries one.
    Error::Runtime(format!("{}: {}", path.display(), crate::io::checkpoint::write_failure(&e.to_string())))
}

/// A resizable dataset of `rows × lanes` (1-D when `lanes` is 0), growing by `per_frame` rows a frame
/// (its chunks: one frame, at most [`CHUNK_ROWS`] rows).
fn new_rows<T: hdf5::H5Type>(
    g: &hdf5::Group,
    name: &str,
    lanes: usize,
    per_frame: usize,
) -> hdf5::Result<hdf5::Dataset> {
    // Chunks allocated as the dataset grows (`resize`), not when first written: under MPI ranks write
    // their rows of a frame independently, and parallel HDF5 allocates chunks only in collective calls.
    // No fill: every row is written.
    let b = g
        .new_dataset::<T>()
        .alloc_time(Some(hdf5::plist::dataset_create::AllocTime::Early))
        .fill_time(hdf5::plist::dataset_create::FillTime::Never);
    let chunk = per_frame.clamp(1, CHUNK_ROWS);
    if lanes == 0 {
        b.shape(0..).chunk(chunk).create(name)
    } else {
        b.shape((0.., lanes)).chunk((chunk, lanes)).create(name)
    }
}

/// Chunk rows of the one-row-per-frame datasets.
const FRAME_CHUNK: usize = 64;

/// Grows a resizable dataset to `rows` rows (every MPI rank alike) and writes `data` (rows of `lanes`,
/// 1-D when `lanes` is 0) into the rows `base + r` of the runs `runs`, in order.
fn put<T: hdf5::H5Type>(
    ds: &hdf5::Dataset,
    data: &[T],
    lanes: usize,
    rows: usize,
    base: usize,
    runs: &[Range<usize>],
) -> hdf5::Result<()> {
    let w = lanes.max(1);
    if lanes == 0 {
        ds.resize(rows)?;
    } else {
        ds.resize((rows, lanes))?;
    }
    let mut from = 0;
    for r in runs.iter().filter(|r| !r.is_empty()) {
        let (a, b) = (base + r.start, base + r.end);
        let part =
            data.get(from * w..(from + r.len()) * w).ok_or_else(|| hdf5::Error::from("a frame array is short"))?;
        if lanes == 0 {
            ds.write_slice(part, a..b)?;
        } else {
            let view = ndarray::ArrayView2::from_shape((r.len(), lanes), part)
                .map_err(|e| hdf5::Error::from(e.to_string()))?;
            ds.write_slice(view, (a..b, ..))?;
        }
        from += r.len();
    }
    Ok(())
}

/// Cuts a resizable dataset back to `rows` rows.
fn truncate(ds: &hdf5::Dataset, rows: usize) -> hdf5::Result<()> {
    let mut shape = ds.shape();
    if shape.first().is_some_and(|&r| r > rows) {
        shape[0] = rows;
        ds.resize(shape)?;
    }
    Ok(())
}

fn write_fixed(g: &hdf5::Group, a: &Array) -> hdf5::Result<()> {
    let shape = if a.lanes == 1 { vec![data_len(&a.data)] } else { vec![data_len(&a.data) / a.lanes, a.lanes] };
    match &a.data {
        Data::F64(v) => g.new_dataset::<f64>().shape(shape).create(a.name)?.write_raw(v),
        Data::U8(v) => g.new_dataset::<u8>().shape(shape).create(a.name)?.write_raw(v),
        Data::I32(v) => g.new_dataset::<i32>().shape(shape).create(a.name)?.write_raw(v),
    }
}

fn data_len(d: &Data) -> usize {
    match d {
        Data::F64(v) => v.len(),
        Data::U8(v) => v.len(),
        Data::I32(v) => v.len(),
    }
}

fn lanes_dim(lanes: usize) -> usize {
    if lanes == 1 {
        0
    } else {
        lanes
    }
}

const CLOCKS: [&str; 4] = ["step", "time", "thermal_time", "flow_time"];

impl File {
    /// Creates the file with its topology and fixed arrays, no frame yet.
    fn create(
        path: &Path,
        layout: Layout,
        fixed: &[Array],
        point_arrays: &[Array],
        cell_arrays: &[Array],
    ) -> Result<Self> {
        let e = |e| h5(path, e);
        let f = unlocked().create(path).map_err(e)?;
        let v = f.create_group("VTKHDF").map_err(e)?;
        v.new_attr::<i64>().shape(2).create("Version").and_then(|a| a.write_raw(&[2i64, 2])).map_err(e)?;
        let ty = FixedAscii::<16>::from_ascii(b"UnstructuredGrid").map_err(|x| Error::Runtime(x.to_string()))?;
        v.new_attr::<FixedAscii<16>>().create("Type").and_then(|a| a.write_scalar(&ty)).map_err(e)?;
        let one =
            |name: &str, n: usize| v.new_dataset::<i64>().shape(1).create(name).and_then(|d| d.write_raw(&[n as i64]));
        one("NumberOfPoints", layout.points()).map_err(e)?;
        one("NumberOfCells", layout.cells()).map_err(e)?;
        one("NumberOfConnectivityIds", layout.connectivity.len()).map_err(e)?;
        v.new_dataset::<i64>()
            .shape(layout.connectivity.len())
            .create("Connectivity")
            .and_then(|d| d.write_raw(&layout.connectivity))
            .map_err(e)?;
        v.new_dataset::<i64>()
            .shape(layout.offsets.len())
            .create("Offsets")
            .and_then(|d| d.write_raw(&layout.offsets))
            .map_err(e)?;
        v.new_dataset::<u8>()
            .shape(layout.types.len())
            .create("Types")
            .and_then(|d| d.write_raw(&layout.types))
            .map_err(e)?;
        new_rows::<f64>(&v, "Points", 3, layout.points()).map_err(e)?;
        let pd = v.create_group("PointData").map_err(e)?;
        let cd = v.create_group("CellData").map_err(e)?;
        let steps = v.create_group("Steps").map_err(e)?;
        steps.new_attr::<i64>().create("NSteps").and_then(|a| a.write_scalar(&0i64)).map_err(e)?;
        new_rows::<f64>(&steps, "Values", 0, FRAME_CHUNK).map_err(e)?;
        for name in ["PartOffsets", "NumberOfParts", "PointOffsets", "CellOffsets", "ConnectivityIdOffsets"] {
            new_rows::<i64>(&steps, name, 0, FRAME_CHUNK).map_err(e)?;
        }
        let pdo = steps.create_group("PointDataOffsets").map_err(e)?;
        let cdo = steps.create_group("CellDataOffsets").map_err(e)?;
        let (np, nc) = (layout.points(), layout.cells());
        for (group, offsets, arrays, rows) in [(&pd, &pdo, point_arrays, np), (&cd, &cdo, cell_arrays, nc)] {
            for a in arrays {
                let lanes = lanes_dim(a.lanes);
                match a.data {
                    Data::F64(_) => new_rows::<f64>(group, a.name, lanes, rows),
                    Data::U8(_) => new_rows::<u8>(group, a.name, lanes, rows),
                    Data::I32(_) => new_rows::<i32>(group, a.name, lanes, rows),
                }
                .map_err(e)?;
                new_rows::<i64>(offsets, a.name, 0, FRAME_CHUNK).map_err(e)?;
            }
        }
        for a in fixed {
            write_fixed(&cd, a).map_err(e)?;
            new_rows::<i64>(&cdo, a.name, 0, FRAME_CHUNK).map_err(e)?;
        }
        let g = f.create_group("granite").map_err(e)?;
        // A fixed-size string, read back without HDF5's global heap (a damaged variable-length string
        // there crashes the library: issue 36).
        let s = FixedAscii::<32>::from_ascii(FORMAT.as_bytes()).map_err(|x| Error::Runtime(x.to_string()))?;
        g.new_attr::<FixedAscii<32>>().create("format").and_then(|a| a.write_scalar(&s)).map_err(e)?;
        new_rows::<u64>(&g, "step", 0, FRAME_CHUNK).map_err(e)?;
        for c in &CLOCKS[1..] {
            new_rows::<f64>(&g, c, 0, FRAME_CHUNK).map_err(e)?;
        }
        f.flush().map_err(e)?;
        Ok(Self { path: path.to_path_buf(), file: f, layout, frames: 0 })
    }

    /// Opens a file this writer made and cuts it back to the frames at or before `step`. `None` when it
    /// cannot be read as one (the caller starts a new file).
    fn reopen(path: &Path, layout: Layout, step: u64) -> Option<Self> {
        let f = unlocked().open_rw(path).ok()?;
        let g = f.group("granite").ok()?;
        let a = g.attr("format").ok()?;
        // Only the fixed-size string this writer makes (an older file's variable-length one is not read).
        if a.dtype().ok()?.to_descriptor().ok()? != hdf5::types::TypeDescriptor::FixedAscii(32) {
            return None;
        }
        let format: FixedAscii<32> = a.read_scalar().ok()?;
        if format.as_str() != FORMAT {
            return None;
        }
        let steps: Vec<u64> = g.dataset("step").ok()?.read_raw().ok()?;
        let keep = steps.iter().take_while(|&&s| s <= step).count();
        let mut file = Self { path: path.to_path_buf(), file: f, layout, frames: keep };
        file.cut(keep).ok()?;
        Some(file)
    }

    /// Every per-frame dataset cut back to `frames` frames.
    fn cut(&mut self, frames: usize) -> hdf5::Result<()> {
        let v = self.file.group("VTKHDF")?;
        let (np, nc) = (self.layout.points(), self.layout.cells());
        truncate(&v.dataset("Points")?, frames * np)?;
        let steps = v.group("Steps")?;
        for name in ["Values", "PartOffsets", "NumberOfParts", "PointOffsets", "CellOffsets", "ConnectivityIdOffsets"] {
            truncate(&steps.dataset(name)?, frames)?;
        }
        for (data, offsets, rows) in [("PointData", "PointDataOffsets", np), ("CellData", "CellDataOffsets", nc)] {
            let (dg, og) = (v.group(data)?, steps.group(offsets)?);
            for name in og.member_names()? {
                truncate(&og.dataset(&name)?, frames)?;
                let ds = dg.dataset(&name)?;
                if ds.is_resizable() {
                    truncate(&ds, frames * rows)?;
                }
            }
        }
        steps.attr("NSteps")?.write_scalar(&(frames as i64))?;
        let g = self.file.group("granite")?;
        for c in CLOCKS {
            truncate(&g.dataset(c)?, frames)?;
        }
        self.file.flush()
    }

    /// Appends one frame, or this MPI rank's rows of it (`out`; every rank calls this together, and
    /// only `out.root` writes the frame's clocks and offsets).
    fn frame(
        &mut self,
        st: &GlobalState,
        clock: f64,
        points: &[Array],
        cells: &[Array],
        out: &Out,
    ) -> hdf5::Result<()> {
        let v = self.file.group("VTKHDF")?;
        let (np, nc) = (self.layout.points(), self.layout.cells());
        let k = self.frames;
        let positions = self.layout.positions(&st.gp, &out.points);
        put(&v.dataset("Points")?, &positions, 3, (k + 1) * np, k * np, &out.points)?;
        // One row a frame, written by the root alone.
        let row = if out.root { 0..1 } else { 0..0 };
        let mine = std::slice::from_ref(&row);
        let one = |ds: hdf5::Dataset, value: &[i64]| put(&ds, value, 0, k + 1, k, mine);
        let steps = v.group("Steps")?;
        put(&steps.dataset("Values")?, &[clock], 0, k + 1, k, mine)?;
        for (name, value) in [
            ("PartOffsets", 0),
            ("NumberOfParts", 1),
            ("PointOffsets", (k * np) as i64),
            ("CellOffsets", 0),
            ("ConnectivityIdOffsets", 0),
        ] {
            one(steps.dataset(name)?, &[value])?;
        }
        for (data, offsets, rows, runs, arrays) in [
            ("PointData", "PointDataOffsets", np, &out.points, points),
            ("CellData", "CellDataOffsets", nc, &out.cells, cells),
        ] {
            let (dg, og) = (v.group(data)?, steps.group(offsets)?);
            for a in arrays {
                let ds = dg.dataset(a.name)?;
                let (lanes, total, base) = (lanes_dim(a.lanes), (k + 1) * rows, k * rows);
                match &a.data {
                    Data::F64(x) => put(&ds, x, lanes, total, base, runs)?,
                    Data::U8(x) => put(&ds, x, lanes, total, base, runs)?,
                    Data::I32(x) => put(&ds, x, lanes, total, base, runs)?,
                }
                one(og.dataset(a.name)?, &[(k * rows) as i64])?;
            }
        }
        // The fixed cell arrays (written once): every frame reads them from row 0.
        let og = steps.group("CellDataOffsets")?;
        for name in og.member_names()? {
            if !cells.iter().any(|a| a.name == name) {
                one(og.dataset(&name)?, &[0])?;
            }
        }
        steps.attr("NSteps")?.write_scalar(&((k + 1) as i64))?;
        let g = self.file.group("granite")?;
        put(&g.dataset("step")?, &[st.step], 0, k + 1, k, mine)?;
        for (c, value) in CLOCKS[1..].iter().zip([st.time, st.thermal_time, st.flow_time]) {
            put(&g.dataset(c)?, &[value], 0, k + 1, k, mine)?;
        }
        self.file.flush()?;
        self.frames += 1;
        Ok(())
    }
}

/// The rows of one file's frame a writer fills (runs of consecutive rows), and whether it also
/// writes the frame's one-row datasets (the whole frame's writer, or MPI rank 0).
struct Out {
    points: Vec<Range<usize>>,
    cells: Vec<Range<usize>>,
    root: bool,
}

/// The pair of field files of a run (`DIR/fields/`), held by subdomain 0 (under MPI: by each rank's first).
pub struct FieldWriter {
    blocks: File,
    joints: File,
    /// Step of the last frame written (a second frame at the same step is the same state: skipped).
    last_step: Option<u64>,
    /// `Steps/Values` is the thermal time (a run with thermal stages), else the mechanical time.
    thermal_clock: bool,
}

impl FieldWriter {
    /// Creates `dir/blocks.vtkhdf` and `dir/joints.vtkhdf` for a new run (replacing earlier ones).
    pub fn create(dir: &Path, model: &Model, thermal_clock: bool) -> Result<Self> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        // The arrays' names and types, from a state of the same declarations with no rows.
        let st = GlobalState::default();
        let none = FrameRows { gridpoints: Vec::new(), zones: Vec::new(), bodies: Vec::new(), subcontacts: Vec::new() };
        let bl = blocks_layout(model);
        let (bp, bc) = blocks_frame(model, &st, &bl, &none);
        let blocks = File::create(&dir.join("blocks.vtkhdf"), bl, &blocks_fixed(model), &bp, &bc)?;
        let joints = File::create(
            &dir.join("joints.vtkhdf"),
            joints_layout(model),
            &joints_fixed(model),
            &[],
            &joints_frame(model, &st, &none),
        )?;
        Ok(Self::of(blocks, joints, None, thermal_clock))
    }

    /// The writer of two open files, their topology released (it is in the files).
    fn of(mut blocks: File, mut joints: File, last_step: Option<u64>, thermal_clock: bool) -> Self {
        blocks.layout.release_topology(false);
        joints.layout.release_topology(true);
        Self { blocks, joints, last_step, thermal_clock }
    }

    /// How far the files are — frames, and the step of the last — closing them: rank 0 makes or
    /// continues the files alone, then every MPI rank opens them with this ([`FieldWriter::open_ranked`]).
    pub fn into_position(self) -> (usize, Option<u64>) {
        (self.blocks.frames, self.last_step)
    }

    /// Opens the files rank 0 made or continued (`frames` frames, the last at `last_step`), on every
    /// MPI rank together (parallel HDF5 over MPI-IO, `MPI_COMM_WORLD`): each rank then writes its own
    /// rows of every frame ([`FieldWriter::frame_rows`]).
    #[cfg(feature = "mpi")]
    pub fn open_ranked(
        dir: &Path,
        model: &Model,
        frames: usize,
        last_step: Option<u64>,
        thermal_clock: bool,
    ) -> Result<Self> {
        let open = |path: PathBuf, layout: Layout| -> Result<File> {
            // SAFETY: MPI is initialised (this runs on a rank); HDF5 duplicates the communicator.
            let comm = unsafe { mpi::ffi::RSMPI_COMM_WORLD };
            let file = hdf5::File::with_options()
                .with_fapl(|p| p.mpio(comm, None).file_locking(false))
                .open_rw(&path)
                .map_err(|e| h5(&path, e))?;
            Ok(File { path, file, layout, frames })
        };
        let blocks = open(dir.join("blocks.vtkhdf"), blocks_layout(model))?;
        let joints = open(dir.join("joints.vtkhdf"), joints_layout(model))?;
        Ok(Self::of(blocks, joints, last_step, thermal_clock))
    }

    /// Continues the files of an earlier run into `dir` from `step` (a restart): frames after it are
    /// cut off. Files that are missing or not readable as granite field files are started anew (a
    /// damaged one is kept beside as `<name>.damaged`); the note says what happened.
    pub fn resume(dir: &Path, model: &Model, step: u64, thermal_clock: bool) -> Result<(Self, Option<String>)> {
        let (b, j) = (dir.join("blocks.vtkhdf"), dir.join("joints.vtkhdf"));
        if b.exists() && j.exists() {
            let blocks = File::reopen(&b, blocks_layout(model), step);
            let joints = File::reopen(&j, joints_layout(model), step);
            if let (Some(blocks), Some(joints)) = (blocks, joints) {
                if blocks.frames == joints.frames {
                    let last_step = Self::last_frame_step(&blocks.file);
                    return Ok((Self::of(blocks, joints, last_step, thermal_clock), None));
                }
            }
        }
        let mut kept = Vec::new();
        for p in [&b, &j] {
            if p.exists() {
                let damaged = p.with_extension("vtkhdf.damaged");
                std::fs::rename(p, &damaged).map_err(|e| Error::io(p, e))?;
                kept.push(damaged.display().to_string());
            }
        }
        let why = if kept.is_empty() {
            format!("{} holds no field files to continue: started at step {step}", dir.display())
        } else {
            format!("could not continue the field files (kept as {}): started at step {step}", kept.join(", "))
        };
        Ok((Self::create(dir, model, thermal_clock)?, Some(why)))
    }

    fn last_frame_step(f: &hdf5::File) -> Option<u64> {
        let steps: Vec<u64> = f.group("granite").ok()?.dataset("step").ok()?.read_raw().ok()?;
        steps.last().copied()
    }

    /// Frames written (or kept) so far.
    pub fn frames(&self) -> usize {
        self.blocks.frames
    }

    /// Appends the state `st` (global order) as one frame to both files, unless the last frame is of
    /// the same step.
    pub fn frame(&mut self, model: &Model, st: &GlobalState) -> Result<()> {
        self.frame_rows(model, st, &FrameRows::all(model), true)
    }

    /// Writes the rows `rows` of one frame of `st` (which holds them, and the positions of every
    /// gridpoint their joint polygons are made of), unless the last frame is of the same step; `root`
    /// writes the frame's one-row datasets too. On MPI ranks every rank calls this together, each with
    /// the rows it owns.
    pub fn frame_rows(&mut self, model: &Model, st: &GlobalState, rows: &FrameRows, root: bool) -> Result<()> {
        if self.last_step == Some(st.step) {
            return Ok(());
        }
        let clock = if self.thermal_clock { st.thermal_time } else { st.time };
        let (p, c) = blocks_frame(model, st, &self.blocks.layout, rows);
        let out = Out {
            points: frames::runs(rows.gridpoints.iter().map(|&g| g as usize)),
            cells: frames::blocks_cell_rows(model, rows),
            root,
        };
        self.blocks.frame(st, clock, &p, &c, &out).map_err(|e| h5(&self.blocks.path, e))?;
        let out = Out {
            points: frames::joints_point_rows(&self.joints.layout, rows),
            cells: frames::runs(rows.subcontacts.iter().map(|&k| k as usize)),
            root,
        };
        let c = joints_frame(model, st, rows);
        self.joints.frame(st, clock, &[], &c, &out).map_err(|e| h5(&self.joints.path, e))?;
        self.last_step = Some(st.step);
        Ok(())
    }
}
