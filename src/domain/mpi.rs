//! The MPI side of the transport (cargo feature `mpi`): [`MpiRanks`] implements [`Ranks`] over rsmpi.
//!
//! `mpirun -np P granite run … --threads T` runs P·T subdomains, rank r the contiguous range
//! [`super::rank_range`] on T threads. Halo links between ranks are non-blocking sends and receives of
//! the packed columns, one message per link and exchange, tagged by entity kind and ordered pair of
//! subdomains (MPI keeps messages of one tag and source in order). The exact reduction is an
//! all-reduce over one element of a contiguous datatype of [`Reduction::WORDS`] words with a
//! user-defined commutative operation that merges two reductions: the exact sums are integer
//! additions, so the result is the same bits however MPI pairs the ranks. The end of a run streams
//! every rank's owned rows to rank 0 column by column in slices of global ids (`domain::stream`), which
//! rank 0 hashes and keeps only where a summary reads them; checkpoints and field frames are written by
//! every rank (parallel HDF5), so nothing gathers a whole state. MPI is initialised
//! with `MPI_THREAD_MULTIPLE`: the subdomain threads of a rank send and receive concurrently.
//!
//! A rank whose subdomain panics or fails calls `MPI_Abort` after printing why, so the others stop
//! instead of waiting for it; a rank killed from outside is noticed by `mpirun`, which ends the rest.

use super::{Ranks, Reduction, RemoteLink};
use mpi::datatype::{MutView, UserDatatype, View};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::os::raw::{c_int, c_void};

/// The tag of the gathers' messages (the halo links' tags start at 1).
const GATHER_TAG: i32 = 0;

/// The processes of an MPI job, seen from one of them.
pub struct MpiRanks {
    rank: usize,
    size: usize,
    max_tag: i64,
    /// The reduction's datatype and operation, made once.
    reduction: (UserDatatype, mpi::collective::UnsafeUserOperation),
}

// SAFETY: the datatype and the operation are MPI handles that MPI_THREAD_MULTIPLE lets any thread use;
// they are created once and only read (freed when the value is dropped, after every thread has ended).
unsafe impl Send for MpiRanks {}
// SAFETY: as above; no method mutates them.
unsafe impl Sync for MpiRanks {}

/// `inoutvec[k] = merge(invec[k], inoutvec[k])` for each of the `len` reductions (one element of the
/// contiguous datatype is one whole [`Reduction`], so MPI never splits one).
unsafe extern "C" fn merge_reductions(
    invec: *mut c_void,
    inoutvec: *mut c_void,
    len: *mut c_int,
    _datatype: *mut mpi::ffi::MPI_Datatype,
) {
    // SAFETY: MPI passes `len` elements of the reduction datatype, each `Reduction::WORDS` u64s.
    let n = unsafe { *len }.max(0) as usize;
    let a = invec as *const [u64; Reduction::WORDS];
    let b = inoutvec as *mut [u64; Reduction::WORDS];
    for k in 0..n {
        // SAFETY: k < len, and the buffers hold len elements; they do not overlap (MPI's contract).
        let (x, y) = unsafe { (&*a.add(k), &mut *b.add(k)) };
        let mut r = Reduction::from_words(y);
        r.merge(&Reduction::from_words(x));
        r.to_words(y);
    }
}

/// Initialises MPI when this process was started by an MPI launcher (`mpirun`, `srun`): `None`
/// otherwise, so a plain `granite run` never touches MPI. The universe finalises MPI when dropped.
pub fn init() -> Option<mpi::environment::Universe> {
    if !super::launched_by_mpi() {
        return None;
    }
    let (universe, threading) = mpi::initialize_with_threading(mpi::Threading::Multiple)?;
    if threading != mpi::Threading::Multiple {
        eprintln!("granite: this MPI library does not offer MPI_THREAD_MULTIPLE (got {threading:?})");
        universe.world().abort(2);
    }
    Some(universe)
}

/// `MPI_TAG_UB` of `MPI_COMM_WORLD` (rsmpi has no wrapper for it); 32767, the least the standard
/// allows, if the attribute is missing.
fn tag_upper_bound() -> i64 {
    let mut value: *mut c_void = std::ptr::null_mut();
    let mut flag: c_int = 0;
    // SAFETY: MPI is initialised; MPI_TAG_UB's value is a pointer to an int owned by MPI.
    unsafe {
        mpi::ffi::MPI_Comm_get_attr(
            mpi::ffi::RSMPI_COMM_WORLD,
            mpi::ffi::MPI_TAG_UB as c_int,
            (&mut value as *mut *mut c_void).cast(),
            &mut flag,
        );
        if flag != 0 && !value.is_null() {
            i64::from(*(value as *const c_int))
        } else {
            32767
        }
    }
}

impl MpiRanks {
    /// The ranks of `MPI_COMM_WORLD`.
    pub fn world(universe: &mpi::environment::Universe) -> Self {
        let world = universe.world();
        let max_tag = tag_upper_bound();
        let words = u64::equivalent_datatype();
        let dtype = UserDatatype::contiguous(Reduction::WORDS as mpi::Count, &words);
        // SAFETY: `merge_reductions` reads and writes exactly the elements MPI passes it.
        let op = unsafe { mpi::collective::UnsafeUserOperation::commutative(merge_reductions) };
        Self { rank: world.rank() as usize, size: world.size() as usize, max_tag, reduction: (dtype, op) }
    }

    fn comm() -> SimpleCommunicator {
        SimpleCommunicator::world()
    }
}

impl Ranks for MpiRanks {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn max_tag(&self) -> i64 {
        self.max_tag
    }

    fn exchange(&self, sends: &[RemoteLink], recvs: &mut [RemoteLink]) {
        let world = Self::comm();
        mpi::request::multiple_scope(sends.len() + recvs.len(), |scope, coll| {
            for link in recvs.iter_mut() {
                let r = world.process_at_rank(link.rank as i32).immediate_receive_into_with_tag(
                    scope,
                    &mut link.buf[..],
                    link.tag,
                );
                coll.add(r);
            }
            for link in sends {
                let s = world.process_at_rank(link.rank as i32).immediate_send_with_tag(scope, &link.buf[..], link.tag);
                coll.add(s);
            }
            let mut done = Vec::new();
            coll.wait_all(&mut done);
        });
    }

    fn all_reduce(&self, r: &mut Reduction) {
        let mut mine = [0u64; Reduction::WORDS];
        r.to_words(&mut mine);
        let mut all = [0u64; Reduction::WORDS];
        let (dtype, op) = &self.reduction;
        // SAFETY: each buffer is exactly one element of `dtype` (Reduction::WORDS u64s).
        let (send, mut recv) = unsafe {
            (
                View::with_count_and_datatype(&mine[..], 1, dtype),
                MutView::with_count_and_datatype(&mut all[..], 1, dtype),
            )
        };
        Self::comm().all_reduce_into(&send, &mut recv, op);
        *r = Reduction::from_words(&all);
    }

    fn sum_u64(&self, v: &mut [u64]) {
        let mine = v.to_vec();
        Self::comm().all_reduce_into(&mine[..], v, mpi::collective::SystemOperation::sum());
    }

    fn send_root(&self, words: &[f64]) {
        Self::comm().process_at_rank(0).send_with_tag(words, GATHER_TAG);
    }

    fn recv_from(&self, from: usize) -> Vec<f64> {
        Self::comm().process_at_rank(from as i32).receive_vec_with_tag::<f64>(GATHER_TAG).0
    }

    fn abort(&self, why: &str, code: i32) -> ! {
        super::say(&format!("granite: {why}; stopping all {} ranks\n", self.size));
        Self::comm().abort(code)
    }
}
