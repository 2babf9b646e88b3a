//! The open set of the search: a bucket queue in front of a 4-ary heap, popping entries in
//! exactly the order of their keys `(f, h, node)` (see [`super`] for what the keys are).

/// A heap entry: `f` bits (high 64), the tie-breaker `h` as `f32` bits (32), the padded node
/// index (low 32). Keys are never negative, so the IEEE bit patterns order like the numbers and
/// one `u128` comparison orders entries by (f, h, node).
pub(super) type Entry = u128;

#[inline(always)]
pub(super) fn entry(f: f64, h: f64, node: u32) -> Entry {
    ((f.to_bits() as u128) << 64) | (((h as f32).to_bits() as u128) << 32) | node as u128
}

#[inline(always)]
pub(super) fn entry_node(e: Entry) -> usize {
    (e as u32) as usize
}

#[inline(always)]
pub(super) fn entry_f(e: Entry) -> f64 {
    f64::from_bits((e >> 64) as u64)
}

/// A 4-ary min-heap with lazy deletion (stale entries are skipped when popped). Four 16-byte
/// children fill one cache line. A one-entry "hot slot" in front of it holds the entry to be
/// popped next when that entry was the last one pushed and is smaller than everything in the
/// heap: the common case of a search walking towards its goal costs no heap operation. The pop
/// order is exactly the order of the keys either way.
#[derive(Default)]
struct Heap {
    v: Vec<Entry>,
    slot: Option<Entry>,
}

impl Heap {
    #[inline(always)]
    fn push(&mut self, e: Entry) {
        match self.slot {
            None => {
                if self.v.first().is_none_or(|&top| e < top) {
                    self.slot = Some(e);
                    return;
                }
            }
            Some(s) => {
                if e < s {
                    self.slot = Some(e);
                    self.push_heap(s);
                    return;
                }
            }
        }
        self.push_heap(e);
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<Entry> {
        match self.slot.take() {
            Some(s) => Some(s),
            None => self.pop_heap(),
        }
    }

    #[inline(always)]
    fn push_heap(&mut self, e: Entry) {
        let v = &mut self.v;
        let mut i = v.len();
        v.push(e);
        // SAFETY: all indices are < v.len().
        unsafe {
            while i > 0 {
                let p = (i - 1) >> 2;
                let pe = *v.get_unchecked(p);
                if pe <= e {
                    break;
                }
                *v.get_unchecked_mut(i) = pe;
                i = p;
            }
            *v.get_unchecked_mut(i) = e;
        }
    }

    #[inline(always)]
    fn pop_heap(&mut self) -> Option<Entry> {
        let last = self.v.pop()?;
        if self.v.is_empty() {
            return Some(last);
        }
        let top = std::mem::replace(&mut self.v[0], last);
        self.sift_down(0);
        Some(top)
    }

    /// Moves the entry at `i` down to its place below `i`.
    #[inline(always)]
    fn sift_down(&mut self, mut i: usize) {
        let v = &mut self.v;
        let n = v.len();
        // SAFETY: all indices are checked against n = v.len(), and i < n.
        unsafe {
            let e = *v.get_unchecked(i);
            loop {
                let c0 = 4 * i + 1;
                if c0 >= n {
                    break;
                }
                let mut c = c0;
                let mut ce = *v.get_unchecked(c0);
                let end = (c0 + 4).min(n);
                for j in c0 + 1..end {
                    let je = *v.get_unchecked(j);
                    if je < ce {
                        ce = je;
                        c = j;
                    }
                }
                if ce >= e {
                    break;
                }
                *v.get_unchecked_mut(i) = ce;
                i = c;
            }
            *v.get_unchecked_mut(i) = e;
        }
    }

    /// The smallest entry, without removing it.
    #[inline(always)]
    fn peek(&self) -> Option<Entry> {
        self.slot.or_else(|| self.v.first().copied())
    }

    /// Replaces the (empty) heap by the entries of `entries`, which gets the old buffer.
    fn fill_from(&mut self, entries: &mut Vec<Entry>) {
        debug_assert!(self.v.is_empty() && self.slot.is_none());
        std::mem::swap(&mut self.v, entries);
        for i in (0..self.v.len().div_ceil(4)).rev() {
            self.sift_down(i);
        }
    }

    fn clear(&mut self) {
        self.v.clear();
        self.slot = None;
    }
}

/// Buckets per unit of `f` in [`Open`].
const BUCKETS_PER_UNIT: f64 = 16.0;
/// Number of buckets in [`Open`]'s ring: one bit each in a `u64` mask. The ring spans 4 units of
/// `f`, more than the 2√2 by which a consistent heuristic lets the keys of the open set spread,
/// and more than the α·√2 + (1 − α)·(√2 + 1) ≤ 2.5 by which a guided push can exceed the key of
/// the node being expanded.
const RING: u64 = 64;

/// The open set, in every mode: a bucket queue in front of the [`Heap`]. Pushed keys exceed the
/// last popped one by a few units at most (2·len(u, v) ≤ 2√2 for the consistent heuristic of the
/// exact modes, less than 2.5 in guided mode, whose keys may also fall below it). `f` is cut
/// into buckets of width 1/[`BUCKETS_PER_UNIT`]; the heap holds the
/// entries of buckets up to the current one `cur`, a ring of unsorted buckets those of the next
/// [`RING`] − 1 buckets, and `far` anything beyond (never used by a consistent heuristic, kept
/// so the order stays exact whatever the keys). A push to a later bucket is an append; a bucket
/// is heapified when it becomes current, so the heap stays as small as one bucket, and the stale
/// entries of nodes closed meanwhile (those left behind when a node's g improved) are dropped
/// first instead of costing a pop each. Buckets are monotone in `f` and the heap is ordered on
/// the whole entry, so the pop order is exactly the order of the keys, as with the heap alone.
#[derive(Default)]
pub(super) struct Open {
    heap: Heap,
    ring: Vec<Vec<Entry>>,
    /// Bit `j` set: `ring[j]` is not empty.
    mask: u64,
    cur: u64,
    far: Heap,
}

/// The bucket of key `f`: monotone in `f`.
#[inline(always)]
fn bucket(f: f64) -> u64 {
    // SAFETY: keys are finite, non-negative and below 2^28, so the product fits an i64: g and h
    // are lengths of at most 2^26 steps (see `STEP_BITS`), weighted in guided mode by α, 1 − α
    // and guidance values in (0, 1] (checked before every guided search).
    unsafe { (f * BUCKETS_PER_UNIT).to_int_unchecked::<i64>() as u64 }
}

impl Open {
    /// Empties the set; the first key pushed will be `f0` (or larger).
    pub(super) fn reset(&mut self, f0: f64) {
        self.heap.clear();
        self.far.clear();
        if self.ring.is_empty() {
            self.ring = vec![Vec::new(); RING as usize];
        }
        while self.mask != 0 {
            self.ring[self.mask.trailing_zeros() as usize].clear();
            self.mask &= self.mask - 1;
        }
        self.cur = bucket(f0);
    }

    #[inline(always)]
    pub(super) fn push(&mut self, e: Entry, f: f64) {
        let b = bucket(f);
        if b <= self.cur {
            self.heap.push(e);
        } else if b - self.cur < RING {
            let j = (b % RING) as usize;
            // SAFETY: the ring has RING buckets (set up by `reset`) and j < RING.
            unsafe { self.ring.get_unchecked_mut(j) }.push(e);
            self.mask |= 1 << j;
        } else {
            self.far.push(e);
        }
    }

    /// Pops the smallest entry. `closed(node)`: the node is closed, so its entries are stale
    /// (they may or may not be dropped before they would be popped).
    #[inline(always)]
    pub(super) fn pop(&mut self, closed: impl Fn(usize) -> bool) -> Option<Entry> {
        loop {
            if let Some(e) = self.heap.pop() {
                return Some(e);
            }
            self.advance(&closed)?;
        }
    }

    /// The heap is empty: makes the next non-empty bucket current, less its stale entries (the
    /// states of a whole bucket are loaded together, not one cache miss per pop). None when the
    /// set is empty.
    #[cold]
    fn advance(&mut self, closed: &impl Fn(usize) -> bool) -> Option<()> {
        if self.mask == 0 {
            let e = self.far.pop()?;
            self.cur = bucket(entry_f(e));
            self.heap.push(e);
        } else {
            let d = self
                .mask
                .rotate_right(((self.cur + 1) % RING) as u32)
                .trailing_zeros();
            self.cur += 1 + d as u64;
            let j = (self.cur % RING) as usize;
            self.mask &= !(1 << j);
            self.ring[j].retain(|&e| !closed(entry_node(e)));
            self.heap.fill_from(&mut self.ring[j]);
        }
        // Keys in `far` that the ring now covers move in.
        while let Some(e) = self.far.peek() {
            if bucket(entry_f(e)) - self.cur >= RING {
                break;
            }
            self.far.pop();
            self.push(e, entry_f(e));
        }
        Some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The heap with its hot slot pops exactly the order of a reference binary heap.
    #[test]
    fn heap_pops_in_key_order() {
        let mut rng = crate::rng::SplitMix64::new(42);
        let mut heap = Heap::default();
        let mut reference = std::collections::BinaryHeap::new();
        for step in 0..20_000u32 {
            if rng.chance(0.55) {
                let e = entry((rng.below(50) as f64) * 0.5, rng.below(5) as f64, step);
                heap.push(e);
                reference.push(std::cmp::Reverse(e));
            } else {
                assert_eq!(heap.pop(), reference.pop().map(|r| r.0));
            }
        }
        while let Some(std::cmp::Reverse(e)) = reference.pop() {
            assert_eq!(heap.pop(), Some(e));
        }
        assert_eq!(heap.pop(), None);
    }

    /// The bucket queue pops exactly the order of a reference binary heap, whatever the keys:
    /// pushes below the current bucket, into the ring and beyond it (`far`) included. Entries of
    /// closed nodes may be dropped early; every other entry comes out in order.
    #[test]
    fn bucket_queue_pops_in_key_order() {
        for closed_nodes in [false, true] {
            let closed = |node: usize| closed_nodes && node.is_multiple_of(3);
            let mut rng = crate::rng::SplitMix64::new(7);
            let mut open = Open::default();
            let mut reference = std::collections::BinaryHeap::new();
            let mut last = 10.0;
            open.reset(last);
            // The next entry of an open node, from the queue and from the reference.
            let pop = |open: &mut Open, reference: &mut std::collections::BinaryHeap<_>| {
                let got = std::iter::from_fn(|| open.pop(closed)).find(|&e| !closed(entry_node(e)));
                let want =
                    std::iter::from_fn(|| reference.pop().map(|r: std::cmp::Reverse<_>| r.0))
                        .find(|&e| !closed(entry_node(e)));
                assert_eq!(got, want);
                got
            };
            for step in 0..50_000u32 {
                if rng.chance(0.55) {
                    // Mostly a little above the last popped key (as in a search), sometimes
                    // below it or far above it.
                    let f = match rng.below(10) {
                        0 => last - rng.below(8) as f64 * 0.25,
                        1 => last + 4.0 + rng.below(400) as f64 * 0.125,
                        _ => last + rng.below(24) as f64 * 0.125,
                    }
                    .max(0.0);
                    let e = entry(f, rng.below(5) as f64, step);
                    open.push(e, f);
                    reference.push(std::cmp::Reverse(e));
                } else if let Some(e) = pop(&mut open, &mut reference) {
                    last = entry_f(e);
                }
            }
            while pop(&mut open, &mut reference).is_some() {}
            assert!(reference.is_empty());
        }
    }
}
