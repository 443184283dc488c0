//! Reading a checkpoint back: every dataset verified against its checksum, the metadata against
//! theirs, and the checks a restart makes of it (the same model, the same scenario up to appended
//! stages); `inspect` for `granite inspect`.

use super::*;

struct Reader<'a> {
    path: &'a Path,
    f: hdf5::File,
    /// File length (bytes).
    len: u64,
}

impl Reader<'_> {
    fn bad(&self, what: impl std::fmt::Display) -> Error {
        Error::Runtime(format!("{}: not a valid granite checkpoint: {what}", self.path.display()))
    }
    fn attr_u64(&self, n: &str) -> Result<u64> {
        self.f.attr(n).and_then(|a| a.read_scalar::<u64>()).map_err(|e| self.bad(format!("{n}: {e}")))
    }
    fn attr_f64(&self, n: &str) -> Result<f64> {
        self.f.attr(n).and_then(|a| a.read_scalar::<f64>()).map_err(|e| self.bad(format!("{n}: {e}")))
    }
    /// A metadata string (`Writer::text`), its size checked against the file before it is read.
    fn text(&self, n: &str) -> Result<String> {
        let at = format!("{TEXT_GROUP}/{n}");
        let ds = self.f.dataset(&at).map_err(|e| self.bad(format!("{at}: {e}")))?;
        let len = match ds.shape()[..] {
            [len] => len as u64,
            _ => return Err(self.bad(format!("{at} is not a string (shape {:?})", ds.shape()))),
        };
        if len != ds.storage_size() || len > self.len {
            return Err(self.bad(format!("{at} has {len} bytes but stores {} (damaged)", ds.storage_size())));
        }
        let bytes =
            if len == 0 { Vec::new() } else { ds.read_raw::<u8>().map_err(|e| self.bad(format!("{at}: {e}")))? };
        if bytes.len() as u64 != len {
            return Err(self.bad(format!("{at}: {} bytes read, {len} stored", bytes.len())));
        }
        String::from_utf8(bytes).map_err(|_| self.bad(format!("{at}: not UTF-8 (damaged)")))
    }
    /// Opens dataset `group/name` of a declared column and checks its shape against the bytes it
    /// stores: `(dataset, path in the file, rows)`.
    fn open_column(&self, group: &str, info: &ColumnInfo) -> Result<(hdf5::Dataset, String, usize)> {
        let at = format!("{group}/{}", info.name);
        let ds = self.f.dataset(&at).map_err(|e| self.bad(format!("{at}: {e}")))?;
        let shape = ds.shape();
        let (rows, lanes) = match shape[..] {
            [r, l] => (r, l),
            _ => return Err(self.bad(format!("{at} has shape {shape:?}, expected (rows, {})", info.lanes))),
        };
        if lanes != info.lanes {
            return Err(self.bad(format!("{at} has {lanes} values per row, the column has {}", info.lanes)));
        }
        // The shape is checked against the bytes the file stores before anything is allocated: a damaged
        // shape must not make the reader ask for petabytes.
        let elem = match info.scalar {
            Scalar::F64 => 8u64,
            Scalar::U8 => 1,
        };
        let need = (rows as u64).checked_mul(lanes as u64).and_then(|n| n.checked_mul(elem));
        if need != Some(ds.storage_size()) || need.is_none_or(|n| n > self.len) {
            return Err(
                self.bad(format!("{at} has shape ({rows}, {lanes}) but stores {} bytes (damaged)", ds.storage_size()))
            );
        }
        Ok((ds, at, rows))
    }
    /// The stored checksum of a dataset.
    fn stored_sum(&self, ds: &hdf5::Dataset, at: &str) -> Result<u64> {
        ds.attr("xxh3").and_then(|a| a.read_scalar()).map_err(|e| self.bad(format!("{at} checksum: {e}")))
    }
    /// Rows `first..first + n` of a column's dataset as lanes.
    fn rows(&self, ds: &hdf5::Dataset, at: &str, info: &ColumnInfo, first: usize, n: usize) -> Result<Vec<f64>> {
        let sel = (first..first + n, ..);
        let v: Vec<f64> = match info.scalar {
            Scalar::F64 => {
                ds.read_slice_2d::<f64, _>(sel).map_err(|e| self.bad(format!("{at}: {e}")))?.into_iter().collect()
            }
            Scalar::U8 => ds
                .read_slice_2d::<u8, _>(sel)
                .map_err(|e| self.bad(format!("{at}: {e}")))?
                .into_iter()
                .map(f64::from)
                .collect(),
        };
        if v.len() != n * info.lanes {
            return Err(self.bad(format!("{at}: {} values read, {} asked", v.len(), n * info.lanes)));
        }
        Ok(v)
    }
    /// Reads dataset `group/name` of a declared column, [`VERIFY_ROWS`] rows at a time, and verifies
    /// its shape and checksum (the rows' hashes are a wrapping sum, so the slices' sums add up): its
    /// lanes and rows, or with `keep` false no lanes (a verification holds one slice at a time).
    fn column(&self, group: &str, info: &ColumnInfo, keep: bool) -> Result<(Vec<f64>, usize)> {
        let (ds, at, rows) = self.open_column(group, info)?;
        let lanes = info.lanes;
        let mut v: Vec<f64> = Vec::with_capacity(if keep { rows * lanes } else { 0 });
        let mut sum = 0u64;
        for first in (0..rows).step_by(VERIFY_ROWS) {
            let n = VERIFY_ROWS.min(rows - first);
            let slice = self.rows(&ds, &at, info, first, n)?;
            sum = sum.wrapping_add(rows_hash(first as u64..(first + n) as u64, lanes, &slice));
            if keep {
                v.extend_from_slice(&slice);
            }
        }
        if self.stored_sum(&ds, &at)? != dataset_hash(&at, rows, lanes, sum) {
            return Err(self.bad(format!("{at}: checksum mismatch (damaged data)")));
        }
        Ok((v, rows))
    }
    /// The rows `held` (sorted global ids) of a column's dataset, handed to `put` as lanes in order
    /// (with the index in `held` of the first),
    /// read in runs of nearby ids (gaps under [`GAP`] rows are read and dropped) of at most
    /// [`VERIFY_ROWS`] rows, and the rows' part of its checksum over `owned` (sorted, a subset of
    /// `held`), hashed as they pass: `(dataset's rows, stored checksum, owned rows' sum)`. No more than
    /// one run is held here.
    fn column_part(
        &self,
        group: &str,
        info: &ColumnInfo,
        held: &[u32],
        owned: &[u32],
        put: &mut dyn FnMut(usize, &[f64]),
    ) -> Result<(usize, u64, u64)> {
        let (ds, at, rows) = self.open_column(group, info)?;
        let l = info.lanes;
        if let Some(&last) = held.last() {
            if last as usize >= rows {
                return Err(self.bad(format!("{at} has {rows} rows, the model has row {last}")));
            }
        }
        let (mut sum, mut next) = (0u64, 0usize);
        let mut lanes = Vec::new();
        let mut start = 0;
        while start < held.len() {
            let mut end = start + 1;
            while end < held.len() && held[end] - held[end - 1] <= GAP && end - start < VERIFY_ROWS {
                end += 1;
            }
            let (a, b) = (held[start] as usize, held[end - 1] as usize + 1);
            let run = self.rows(&ds, &at, info, a, b - a)?;
            lanes.clear();
            for &g in &held[start..end] {
                let r = g as usize - a;
                let row = &run[r * l..(r + 1) * l];
                // The owned rows among them, by a walk of the two sorted lists.
                if owned.get(next) == Some(&g) {
                    sum = sum.wrapping_add(rows_hash(std::iter::once(u64::from(g)), l, row));
                    next += 1;
                }
                lanes.extend_from_slice(row);
            }
            put(start, &lanes);
            start = end;
        }
        if next != owned.len() {
            return Err(Error::Runtime(format!(
                "{at}: owned row {} is not among the rows read (a bug in granite)",
                owned[next]
            )));
        }
        Ok((rows, self.stored_sum(&ds, &at)?, sum))
    }
}

/// Rows between two wanted ones that a partial read reads through rather than starting a new
/// hyperslab.
const GAP: u32 = 256;

/// Rows a whole-dataset read takes at a time.
const VERIFY_ROWS: usize = 65_536;

/// The rows one MPI rank reads of a checkpoint ([`read_part`]): per entity kind (index of
/// [`Entity::ALL`]), the global ids its subdomains hold (sorted, unique) and those they own (sorted,
/// a subset), whose rows it adds to the checksums.
#[derive(Clone, Debug, Default)]
pub struct Want {
    /// Ids held, per kind.
    pub held: [Vec<u32>; 5],
    /// Ids owned, per kind.
    pub owned: [Vec<u32>; 5],
}

/// What a partial read leaves to verify with the other ranks: per checkpointed dataset (in
/// [`super::datasets`] order) its path, rows, lanes, stored checksum and this rank's owned rows' sum;
/// and the rows of each entity kind in the file.
#[derive(Clone, Debug, Default)]
pub struct Part {
    /// `(path, rows, lanes, stored checksum, owned rows' sum)` per dataset.
    pub sums: Vec<(String, usize, usize, u64, u64)>,
    /// Rows per entity kind in the file.
    pub rows: [usize; 5],
}

impl Part {
    /// The datasets whose checksums the summed owned rows (`totals`, one per dataset: every rank's
    /// sums added) do not match.
    pub fn mismatched(&self, totals: &[u64]) -> Vec<&str> {
        self.sums
            .iter()
            .zip(totals)
            .filter(|((at, rows, lanes, stored, _), &t)| *stored != dataset_hash(at, *rows, *lanes, t))
            .map(|((at, ..), _)| at.as_str())
            .collect()
    }
}

/// Reads and verifies a checkpoint (format, version, every checksum).
pub fn read(path: &Path) -> Result<Checkpoint> {
    read_with(path, None, true, None).map(|(ck, _)| ck)
}

/// Reads the metadata of a checkpoint and only the rows `want` names, verifying everything but the
/// datasets' checksums, which need every rank's rows: [`Part`] holds this rank's share of them (an
/// MPI rank's restart, `run`). The state's sets hold the rows read, their global ids in `global()`.
pub fn read_part(path: &Path, want: &Want) -> Result<(Checkpoint, Part)> {
    read_with(path, Some(want), true, None)
}

/// The rows of a partial read as they are read: `(entity kind, column index in the kind's set, index in
/// [`Want::held`] of the first row, the rows' lanes)`, consecutive rows of `held`, each column's from
/// its first row on.
pub type ColumnSink<'a> = dyn FnMut(Entity, usize, usize, &[f64]) + 'a;

/// [`read_part`] handing the rows of each checkpointed column to `sink` a run at a time, as they are
/// read (at most 65 536 rows): the state returned holds the clocks and no rows, so that a restart
/// never holds its rows anywhere but where `sink` puts them.
pub fn read_part_into(path: &Path, want: &Want, sink: &mut ColumnSink) -> Result<(Checkpoint, Part)> {
    read_with(path, Some(want), true, Some(sink))
}

/// Verifies a checkpoint as [`read`] does — its metadata, every dataset's shape and checksum — holding
/// one slice of one dataset at a time: the checkpoint without its rows (`restart latest` looks for the
/// newest valid file this way on every rank before reading the rows it needs).
pub fn verify(path: &Path) -> Result<Checkpoint> {
    read_with(path, None, false, None).map(|r| r.0)
}

fn read_with(
    path: &Path,
    want: Option<&Want>,
    keep: bool,
    mut sink: Option<&mut ColumnSink>,
) -> Result<(Checkpoint, Part)> {
    if !path.exists() {
        return Err(Error::Runtime(format!("{}: no such checkpoint file", path.display())));
    }
    if path.is_dir() {
        return Err(Error::Runtime(format!("{}: is a directory, not a checkpoint file", path.display())));
    }
    // Open only regular files: a FIFO or a device would block or stream forever.
    if !path.metadata().map(|m| m.is_file()).unwrap_or(false) {
        return Err(Error::Runtime(format!("{}: not a regular file, not a checkpoint", path.display())));
    }
    let f = hdf5::File::open(path).map_err(|_| {
        Error::Runtime(format!(
            "{}: not a valid granite checkpoint: not a readable HDF5 file (truncated or damaged)",
            path.display()
        ))
    })?;
    let len = path.metadata().map(|m| m.len()).unwrap_or(0);
    let r = Reader { path, f, len };
    // The version first (a fixed-size attribute): older files keep their strings where this reader does
    // not look for them.
    let version: u32 =
        r.f.attr("format_version").and_then(|a| a.read_scalar()).map_err(|e| r.bad(format!("format_version: {e}")))?;
    if version != FORMAT_VERSION {
        return Err(Error::Runtime(format!(
            "{}: checkpoint format version {version}, this granite reads version {FORMAT_VERSION} (rerun from the \
             start, or continue with the granite that wrote it)",
            path.display()
        )));
    }
    let format = r.text("format")?;
    if format != FORMAT {
        return Err(r.bad(format!("format is '{format}'")));
    }
    let mut state = GlobalState {
        step: r.attr_u64("step")?,
        time: r.attr_f64("time")?,
        dt: r.attr_f64("dt")?,
        dt_th: r.attr_f64("dt_th")?,
        thermal_time: r.attr_f64("thermal_time")?,
        flow_time: r.attr_f64("flow_time")?,
        servo: crate::domain::ServoState { speed: r.attr_f64("servo_speed")?, peak: r.attr_f64("servo_peak")? },
        ..Default::default()
    };
    let mut part = Part::default();
    for e in Entity::ALL {
        let group = e.group();
        let set = state.set_mut(e);
        let mut rows: Option<usize> = None;
        for (k, info) in set.infos().iter().enumerate() {
            if !info.has(CKPT) {
                continue;
            }
            let n = match want {
                None => {
                    let (lanes, n) = r.column(group, info, keep)?;
                    set.column_mut(k).set_lanes(&lanes);
                    n
                }
                Some(w) => {
                    // Into the sink as its rows are read, or built so into a column reserved once.
                    let (held, owned) = (&w.held[e.index()], &w.owned[e.index()]);
                    let (n, stored, sum) = match sink.as_mut() {
                        Some(sink) => r.column_part(group, info, held, owned, &mut |at, l| sink(e, k, at, l))?,
                        None => {
                            set.column_mut(k).start_rows(held.len());
                            let col = set.column_mut(k);
                            r.column_part(group, info, held, owned, &mut |_, l| col.extend_lanes(l))?
                        }
                    };
                    part.sums.push((format!("{group}/{}", info.name), n, info.lanes, stored, sum));
                    n
                }
            };
            if rows.is_some_and(|m| m != n) {
                return Err(r.bad(format!(
                    "{group}/{} has {n} rows, other columns of {group} {}",
                    info.name,
                    rows.unwrap_or(0)
                )));
            }
            rows = Some(n);
        }
        let n = rows.unwrap_or(0);
        part.rows[e.index()] = n;
        match want {
            None => set.set_global(Vec::new(), n),
            Some(_) if sink.is_some() => set.set_global(Vec::new(), 0),
            Some(w) => {
                let held = w.held[e.index()].clone();
                let k = held.len();
                set.set_global(held, k);
            }
        }
    }
    let stages_json = r.text("stages_done")?;
    let stages_done: Vec<StageSummary> =
        serde_json::from_str(&stages_json).map_err(|e| r.bad(format!("stages_done: {e}")))?;
    let ck = Checkpoint {
        granite_version: r.text("granite_version")?,
        scenario_name: r.text("scenario_name")?,
        scenario_text: r.text("scenario_text")?,
        model_fingerprint: r.attr_u64("model_fingerprint")?,
        stage: r.attr_u64("stage")?,
        stage_step: r.attr_u64("stage_step")?,
        cycle: r.attr_u64("cycle")?,
        ratio: r.attr_f64("ratio")?,
        stages_done,
        history: match (r.f.attr("history_rows").is_ok(), r.f.attr("history_xxh3").is_ok()) {
            (true, true) => Some(crate::io::history::HistoryRecord {
                rows: r.attr_u64("history_rows")?,
                digest: r.attr_u64("history_xxh3")?,
            }),
            (false, false) => None,
            _ => return Err(r.bad("history_rows and history_xxh3 come together".to_string())),
        },
        state,
    };
    if r.attr_u64("meta_xxh3")? != meta_hash(&ck, &stages_json) {
        return Err(r.bad("metadata checksum mismatch (damaged attributes)"));
    }
    Ok((ck, part))
}

/// Fingerprint of a model: counts and reference geometry, hashed.
pub fn fingerprint(m: &Model) -> u64 {
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    for n in [m.gridpoints.len(), m.zones.len(), m.subcontacts.node.len(), m.bodies.block.len(), m.blocks.poly.len()] {
        h.update(&(n as u64).to_le_bytes());
    }
    // Block by block, in id order (a block's positions made again where they are not held).
    for b in 0..m.blocks.poly.len() {
        for p in m.block_positions(b).iter() {
            for c in p.iter() {
                h.update(&c.to_le_bytes());
            }
        }
    }
    for (k, n) in m.subcontacts.node.iter().enumerate() {
        h.update(&n.to_le_bytes());
        for t in m.subcontacts.target[k] {
            h.update(&t.to_le_bytes());
        }
    }
    h.digest()
}

/// Refuses a checkpoint that does not belong to this scenario's model.
pub fn check_matches(path: &Path, ck: &Checkpoint, scenario_name: &str, model: &Model) -> Result<()> {
    let rows: Vec<usize> = ck.state.sets().iter().map(|s| s.n_owned()).collect();
    check_model(path, ck, &rows, scenario_name, model)
}

/// [`check_matches`] with the file's rows per entity kind given (a partial read's [`Part::rows`]).
pub fn check_model(path: &Path, ck: &Checkpoint, rows: &[usize], scenario_name: &str, model: &Model) -> Result<()> {
    if ck.scenario_name != scenario_name {
        return Err(Error::Runtime(format!(
            "{}: checkpoint of scenario '{}', not of '{scenario_name}'",
            path.display(),
            ck.scenario_name
        )));
    }
    let counts_match = Entity::ALL.into_iter().zip(rows).all(|(e, &n)| n == GlobalState::count(model, e));
    if ck.model_fingerprint != fingerprint(model) || !counts_match {
        return Err(Error::Runtime(format!(
            "{}: checkpoint of a different model of scenario '{scenario_name}' (geometry, zoning or contacts changed)",
            path.display()
        )));
    }
    Ok(())
}

/// The first place where two JSON values differ: `(dotted path, checkpoint's value, scenario's value)`.
fn first_difference(a: &serde_json::Value, b: &serde_json::Value, path: &str) -> Option<(String, String, String)> {
    use serde_json::Value;
    let join = |k: &str| if path.is_empty() { k.to_string() } else { format!("{path}.{k}") };
    let show = |v: Option<&Value>| {
        let s = v.map(|v| v.to_string()).unwrap_or_else(|| "(absent)".into());
        if s.chars().count() > 60 {
            format!("{}…", s.chars().take(60).collect::<String>())
        } else {
            s
        }
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| match (x.get(k), y.get(k)) {
                (Some(p), Some(q)) => first_difference(p, q, &join(k)),
                (p, q) => Some((join(k), show(p), show(q))),
            })
        }
        (Value::Array(x), Value::Array(y)) => {
            let common =
                x.iter().zip(y).enumerate().find_map(|(i, (p, q))| first_difference(p, q, &join(&i.to_string())));
            common.or_else(|| {
                (x.len() != y.len()).then(|| (format!("{path} (entries)"), x.len().to_string(), y.len().to_string()))
            })
        }
        _ if a == b => None,
        _ => Some((path.to_string(), show(Some(a)), show(Some(b)))),
    }
}

/// Refuses a restart whose scenario is not the one the checkpoint ran (after `--set` overrides): every
/// resolved value is compared and the first difference named. With `force`, stages appended after the
/// checkpoint's and a changed `[output]` are accepted; nothing else (the `description` is free text,
/// the `reference` a comparison, `mechanics.ghost_zones` a choice of message rounds with the same
/// bits).
pub fn check_same_scenario(path: &Path, ck: &Checkpoint, current: &Scenario, force: bool) -> Result<()> {
    let (then, _) = crate::scenario::load_str("checkpoint", &ck.scenario_text, &[]).map_err(|e| {
        Error::Runtime(format!("{}: the checkpoint's scenario text does not load: {e}", path.display()))
    })?;
    let value = |s: &Scenario| serde_json::to_value(s).map_err(|e| Error::Runtime(e.to_string()));
    let (mut a, mut b) = (value(&then)?, value(current)?);
    for v in [&mut a, &mut b] {
        if let Some(o) = v.as_object_mut() {
            o.remove("description");
            o.remove("reference");
            // How ghost zones' forces arrive changes no bit (`mechanics.ghost_zones`).
            if let Some(m) = o.get_mut("mechanics").and_then(|m| m.as_object_mut()) {
                m.remove("ghost_zones");
            }
            if force {
                o.remove("output");
            }
        }
    }
    if force {
        // Stages may be appended: compare the checkpoint's stages with as many of the scenario's.
        let n = then.stages.len();
        if let Some(st) = b.get_mut("stages").and_then(|s| s.as_array_mut()) {
            if st.len() >= n {
                st.truncate(n);
            }
        }
    }
    match first_difference(&a, &b, "") {
        None => Ok(()),
        Some((at, x, y)) => Err(Error::Runtime(format!(
            "{}: the checkpoint ran another scenario: {at}: checkpoint {x}, scenario {y} (a restart continues the \
             model it stopped; --restart-force accepts only appended stages and a changed [output])",
            path.display()
        ))),
    }
}

/// A human-readable description: metadata and dataset sizes.
pub fn inspect(path: &Path) -> Result<String> {
    let ck = read(path)?;
    let bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    let mut out = String::new();
    use std::fmt::Write as _;
    let _ = writeln!(
        out,
        "{}: {FORMAT} version {FORMAT_VERSION}, written by granite {}",
        path.display(),
        ck.granite_version
    );
    let _ = writeln!(out, "  scenario '{}', model fingerprint {:016x}", ck.scenario_name, ck.model_fingerprint);
    let _ = writeln!(
        out,
        "  step {}, time {} s, dt {} s; schedule entry {} at step {} of it (cycle {}); thermal time {} s, \
         thermal dt {} s; fluid time {} s; servo speed {}, peak load {} N; last ratio {:e}",
        ck.state.step,
        ck.state.time,
        ck.state.dt,
        ck.stage,
        ck.stage_step,
        ck.cycle,
        ck.state.thermal_time,
        ck.state.dt_th,
        ck.state.flow_time,
        ck.state.servo.speed,
        ck.state.servo.peak,
        ck.ratio
    );
    let _ = writeln!(
        out,
        "  finished stages: {}",
        ck.stages_done
            .iter()
            .map(|s| format!("{} ({} steps, {})", s.name, s.steps, s.ended_by))
            .collect::<Vec<_>>()
            .join(", ")
    );
    // Only what `read` verified is shown: the declared columns with the rows read, never attributes or
    // members of the file that no checksum covers (a damaged unit string crashed HDF5, issue 36).
    let mut state = ck.state;
    for e in Entity::ALL {
        let g = e.group();
        let set = state.set_mut(e);
        for (k, info) in set.infos().iter().enumerate() {
            if !info.has(CKPT) {
                continue;
            }
            let rows = set.column(k).len();
            let kind = match info.scalar {
                Scalar::F64 => "f64",
                Scalar::U8 => "u8",
            };
            let _ = writeln!(out, "  /{g}/{}: [{rows}, {}] {kind} [{}]", info.name, info.lanes, info.unit);
        }
    }
    let _ = writeln!(out, "  {} bytes, all checksums verified", bytes);
    Ok(out)
}
