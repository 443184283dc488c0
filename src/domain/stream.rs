//! The end state streamed to MPI rank 0 in slices of global ids ([`stream_columns`]): no rank, rank 0
//! included, ever holds a whole column of the model beyond what it asks to keep. Rank 0 receives the
//! columns one at a time in the order of [`Entity::ALL`] and of each kind's column table, each in slices
//! of [`SLICE`] consecutive global ids, every rank sending the rows it owns in the slice; rank 0 hands
//! each slice, complete and in global-id order, to a sink (the state hash, the columns the summaries
//! read). The same order as a column of the gathered state, so a hash over the slices is the hash over
//! the gathered columns.

use super::columns::{ColumnInfo, Entity, CKPT};
use super::state::GlobalState;
use super::{Ranks, Subdomain};
use crate::model::Model;

/// Consecutive global ids of one slice (one message from each rank).
pub const SLICE: usize = 1 << 16;

/// What rank 0 is handed of each slice: the kind, the column's index in its table and the column, the
/// slice's global ids and their lanes in order.
pub type Sink<'a> = dyn FnMut(Entity, usize, &ColumnInfo, std::ops::Range<usize>, &[f64]) + 'a;

/// Streams every checkpointed column `want` names, of the owned rows of `subs` (this rank's
/// subdomains), to rank 0, which calls `sink(kind, column index, column, ids, lanes)` for each slice of
/// ids in order (once with an empty range for a kind of no entity). Every rank calls it with the same
/// `want`. `Err` on rank 0 when a slice does not add up (a row twice, or none); the caller must then
/// stop every rank (the others may still be sending).
pub fn stream_columns(
    ranks: &dyn Ranks,
    model: &Model,
    subs: &[&Subdomain],
    want: &dyn Fn(Entity, &ColumnInfo) -> bool,
    sink: &mut Sink,
) -> Result<(), String> {
    let root = ranks.rank() == 0;
    let table = GlobalState::default();
    for e in Entity::ALL {
        let n = GlobalState::count(model, e);
        // Each subdomain's owned rows in global-id order (4 B a row, for this kind only).
        let orders: Vec<Vec<u32>> = subs
            .iter()
            .map(|s| {
                let set = s.sets()[e.index()];
                let g = set.global();
                let mut o: Vec<u32> = (0..set.n_owned() as u32).collect();
                o.sort_unstable_by_key(|&r| g[r as usize]);
                o
            })
            .collect();
        for (k, info) in table.sets()[e.index()].infos().iter().enumerate() {
            if !info.has(CKPT) || !want(e, info) {
                continue;
            }
            let lanes = info.lanes;
            let mut cursor = vec![0usize; subs.len()];
            let mut a = 0;
            loop {
                let b = (a + SLICE).min(n);
                let (mut ids, mut vals) = (Vec::new(), Vec::new());
                for (si, s) in subs.iter().enumerate() {
                    let set = s.sets()[e.index()];
                    let (g, o) = (set.global(), &orders[si]);
                    let start = cursor[si];
                    let end = start + o[start..].iter().take_while(|&&r| (g[r as usize] as usize) < b).count();
                    let rows = &o[start..end];
                    ids.extend(rows.iter().map(|&r| f64::from_bits(u64::from(g[r as usize]))));
                    set.column(k).pack(rows, &mut vals);
                    cursor[si] = end;
                }
                if root {
                    let mut slice = Slice { a, lanes, buf: vec![0.0; (b - a) * lanes], seen: vec![false; b - a] };
                    slice.place(&ids, &vals).map_err(|w| format!("rank 0: {}: {w}", info.name))?;
                    drop((ids, vals));
                    for from in 1..ranks.size() {
                        let msg = ranks.recv_from(from);
                        let count = msg.first().map(|w| w.to_bits() as usize).unwrap_or(usize::MAX);
                        if count > b - a || msg.len() != 1 + count * (1 + lanes) {
                            return Err(format!("rank {from}: {}: a slice of {} words", info.name, msg.len()));
                        }
                        let (ids, vals) = msg[1..].split_at(count);
                        slice.place(ids, vals).map_err(|w| format!("rank {from}: {}: {w}", info.name))?;
                    }
                    if let Some(miss) = slice.seen.iter().position(|&s| !s) {
                        return Err(format!("{}: no rank owns row {}", info.name, a + miss));
                    }
                    sink(e, k, info, a..b, &slice.buf);
                } else {
                    let mut msg = Vec::with_capacity(1 + ids.len() + vals.len());
                    msg.push(f64::from_bits(ids.len() as u64));
                    msg.extend_from_slice(&ids);
                    msg.extend_from_slice(&vals);
                    drop((ids, vals));
                    ranks.send_root(&msg);
                }
                a = b;
                if a >= n {
                    break;
                }
            }
        }
    }
    Ok(())
}

/// One slice being filled on rank 0: the lanes of ids `a..a + seen.len()`.
struct Slice {
    a: usize,
    lanes: usize,
    buf: Vec<f64>,
    seen: Vec<bool>,
}

impl Slice {
    /// Puts the rows `ids` (global ids as bits) with their lanes `vals`; refuses a row outside the
    /// slice or given twice.
    fn place(&mut self, ids: &[f64], vals: &[f64]) -> Result<(), String> {
        for (j, w) in ids.iter().enumerate() {
            let id = w.to_bits() as usize;
            let Some(at) = id.checked_sub(self.a).filter(|&at| at < self.seen.len()) else {
                return Err(format!("row {id} outside the slice from {}", self.a));
            };
            if std::mem::replace(&mut self.seen[at], true) {
                return Err(format!("row {id} sent twice"));
            }
            let l = self.lanes;
            self.buf[at * l..(at + 1) * l].copy_from_slice(&vals[j * l..(j + 1) * l]);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::columns::{Entity, CKPT, HASH};
    use super::super::state::GlobalState;

    /// The stream carries checkpointed columns only; the state hash over it is the gathered state's
    /// only if every hashed column is one of them (a hashed column outside would be empty in the
    /// gathered state and absent from the stream).
    #[test]
    fn every_hashed_column_is_checkpointed() {
        let st = GlobalState::default();
        let mut hashed = 0;
        for (e, set) in Entity::ALL.into_iter().zip(st.sets()) {
            for c in set.infos() {
                assert!(!c.has(HASH) || c.has(CKPT), "{e:?} {} is hashed, not checkpointed", c.name);
                hashed += usize::from(c.has(HASH));
            }
        }
        assert!(hashed > 40, "{hashed} hashed columns");
    }
}
