//! Past sample sets: the [`PastSamples`] trait and the [`History`] ring buffer.
//!
//! The TVD estimators compare the current decision's samples with the sample sets drawn at earlier
//! decisions. [`PastSamples::back`]`(k)` is the set drawn `k` decisions ago (`k = 1` is the previous one).
//! A slice of [`Chunks`] (oldest first) is a `PastSamples`, and so is a [`History`], which keeps copies
//! of the last `capacity` sets and reuses its buffers (no allocation once every slot has been filled
//! with sets of the same size).
//!
//! ```
//! let a = [[1.0f32, 1.0]; 2];
//! let b = [[2.0f32, 2.0]; 2];
//! let mut h = tvd::History::new(1);
//! h.push(tvd::Chunks::new(&a, 1, 2).unwrap());
//! h.push(tvd::Chunks::new(&b, 1, 2).unwrap()); // evicts `a`
//! use tvd::PastSamples;
//! assert_eq!(h.count(), 1);
//! assert_eq!(h.back(1).unwrap().get(0, 0), [2.0, 2.0]);
//! ```

use crate::Chunks;

/// Sample sets drawn at earlier decisions, addressed by how many decisions ago they were drawn.
pub trait PastSamples {
    /// Number of past sets available.
    fn count(&self) -> usize;
    /// The set drawn `k` decisions ago (`k = 1`: the previous decision); `None` if `k == 0` or `k > count()`.
    fn back(&self, k: usize) -> Option<Chunks<'_>>;
}

/// A slice of sets ordered **oldest first**: `back(1)` is the last element.
impl PastSamples for [Chunks<'_>] {
    fn count(&self) -> usize {
        self.len()
    }

    fn back(&self, k: usize) -> Option<Chunks<'_>> {
        if k == 0 || k > self.len() {
            None
        } else {
            Some(self[self.len() - k])
        }
    }
}

#[derive(Clone, Debug, Default)]
struct Slot {
    data: Vec<[f32; 2]>,
    n: usize,
    ph: usize,
}

/// Copies of the last `capacity` sample sets, in a ring buffer that reuses its allocations.
#[derive(Clone, Debug)]
pub struct History {
    capacity: usize,
    slots: Vec<Slot>,
    next: usize,
    len: usize,
}

impl History {
    /// An empty history keeping at most `capacity` sets (`0`: keeps nothing). Slots are allocated lazily.
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity,
            slots: Vec::new(),
            next: 0,
            len: 0,
        }
    }

    /// Most sets kept.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Number of sets currently kept.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` when no set is kept.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Records a copy of `set` as the newest one, evicting the oldest when full.
    pub fn push(&mut self, set: Chunks<'_>) {
        if self.capacity == 0 {
            return;
        }
        if self.next == self.slots.len() {
            self.slots.push(Slot::default());
        }
        let slot = &mut self.slots[self.next];
        slot.data.clear();
        slot.data.extend_from_slice(set.as_slice());
        slot.n = set.n();
        slot.ph = set.ph();
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Forgets every set (keeps the buffers for reuse), e.g. at the start of an episode.
    pub fn clear(&mut self) {
        self.next = 0;
        self.len = 0;
    }
}

impl PastSamples for History {
    fn count(&self) -> usize {
        self.len
    }

    fn back(&self, k: usize) -> Option<Chunks<'_>> {
        if k == 0 || k > self.len {
            return None;
        }
        let slot = &self.slots[(self.next + self.capacity - k) % self.capacity];
        Some(Chunks::new(&slot.data, slot.n, slot.ph).expect("slot holds a valid set"))
    }
}
