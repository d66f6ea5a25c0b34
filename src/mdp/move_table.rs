//! PURE: the x-y moves and expected rewards of every (state, action), stored once per
//! distinct x-y cell's worth of them.
//!
//! With a uniform or terrain-designated wind, the x-y part of a move (where the lower
//! target cell lies relative to the state's own, and the two upper fractions) depends on the
//! cell only through its wind, except near the grid's edges (where the mass leaving is
//! normalised onto the border) and near a wind's edge (where a walk looks up another wind):
//! a 200 × 200 grid has a few thousand distinct cells' worth, not 40 000. The expected
//! rewards are zero in most cells of gentle terrain. So each x-y cell holds two indices, one
//! into a table of distinct [`XyShape`] blocks and one into a table of distinct reward
//! blocks (`3 · nψ · nψ̇` entries each, action major, then lane), both deduplicated by their
//! exact bits: every cell reads bitwise what it would read from its own copy, so the sweep's
//! arithmetic, and every value, is unchanged. A wind where every cell differs (`flow:`,
//! `field:`) shares little and costs what per-cell tables cost, 16 bytes per (state, action).

use std::collections::HashMap;

/// The x-y part of one (state, action) relative to the state's own x-y cell: 12 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct XyShape {
    /// From the start of the state's own x-y cell's values to the start of its lower target
    /// cell's, in the padded array ([`super::layout::Layout::cell_start`]):
    /// `(dbx · (ny + 2) + dby) · block`.
    pub rel: i32,
    /// Fraction that lands in x cell `bx + 1` (the rest lands in `bx`).
    pub fx: f32,
    /// Fraction that lands in y cell `by + 1`.
    pub fy: f32,
}

/// Anything whose exact bits identify it, for [`Blocks`].
pub trait Bits: Copy {
    /// The bits of `self`, as words.
    fn words(&self) -> [u32; 3];
}

impl Bits for XyShape {
    fn words(&self) -> [u32; 3] {
        [self.rel as u32, self.fx.to_bits(), self.fy.to_bits()]
    }
}

impl Bits for f32 {
    fn words(&self) -> [u32; 3] {
        [self.to_bits(), 0, 0]
    }
}

/// A hash of a block's bits (a multiply-rotate mix: fast, and collisions only cost a
/// comparison).
pub fn hash_block<T: Bits>(block: &[T]) -> u64 {
    let mut h: u64 = 0x243f_6a88_85a3_08d3;
    for x in block {
        for w in x.words() {
            h = (h.rotate_left(5) ^ u64::from(w)).wrapping_mul(0x517c_c1b7_2722_0a95);
        }
    }
    h
}

/// Blocks per segment of a [`Blocks`] table.
const SEGMENT_BLOCKS: usize = 64;

/// Blocks of `len` entries, each stored once: [`Blocks::intern`] returns the index of a
/// block bitwise equal to the one given, adding it if there is none.
///
/// The blocks live in segments of [`SEGMENT_BLOCKS`], each allocated once at its full size:
/// a table that grows never copies itself (a doubling vector would hold up to three times
/// its blocks while it moves, and twice them after), so its peak is its size plus one
/// segment, even when every cell's block differs.
#[derive(Debug, Clone)]
pub struct Blocks<T> {
    len: usize,
    count: usize,
    segments: Vec<Vec<T>>,
    /// Block indices by the hash of their bits.
    by_hash: HashMap<u64, Vec<u32>>,
}

impl<T: Bits> Blocks<T> {
    pub fn new(len: usize) -> Self {
        Blocks {
            len,
            count: 0,
            segments: Vec::new(),
            by_hash: HashMap::new(),
        }
    }

    /// The index of `block` (`len` entries, hashed by [`hash_block`] as `hash`).
    ///
    /// # Panics
    /// If `block` is not `len` long, or there are more than `u32::MAX` blocks.
    pub fn intern(&mut self, block: &[T], hash: u64) -> u32 {
        assert_eq!(block.len(), self.len, "a block of the table's length");
        let same = |a: &[T]| a.iter().zip(block).all(|(x, y)| x.words() == y.words());
        if let Some(found) = self
            .by_hash
            .get(&hash)
            .and_then(|candidates| candidates.iter().copied().find(|&i| same(self.get(i))))
        {
            return found;
        }
        let i = u32::try_from(self.count).expect("fewer than 2^32 blocks");
        if self.count.is_multiple_of(SEGMENT_BLOCKS) {
            self.segments
                .push(Vec::with_capacity(SEGMENT_BLOCKS * self.len));
        }
        let last = self.segments.last_mut().expect("a segment with room");
        last.extend_from_slice(block);
        self.count += 1;
        self.by_hash.entry(hash).or_default().push(i);
        i
    }

    /// Block `i`.
    #[inline(always)]
    pub fn get(&self, i: u32) -> &[T] {
        let i = i as usize;
        &self.segments[i / SEGMENT_BLOCKS][(i % SEGMENT_BLOCKS) * self.len..][..self.len]
    }

    /// How many distinct blocks.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Every entry of block `i`, to break a table in tests of the checks that guard it.
    #[cfg(test)]
    pub fn block_mut(&mut self, i: u32) -> &mut [T] {
        let i = i as usize;
        &mut self.segments[i / SEGMENT_BLOCKS][(i % SEGMENT_BLOCKS) * self.len..][..self.len]
    }

    /// Drop the index (a finished table is only read) and the last segment's spare room.
    pub fn freeze(&mut self) {
        self.by_hash = HashMap::new();
        if let Some(last) = self.segments.last_mut() {
            last.shrink_to_fit();
        }
    }

    /// Heap bytes of the stored blocks.
    pub fn heap_bytes(&self) -> usize {
        self.segments
            .iter()
            .map(|s| s.capacity() * std::mem::size_of::<T>())
            .sum::<usize>()
            + self.segments.capacity() * std::mem::size_of::<Vec<T>>()
    }
}

/// The moves and rewards of every x-y cell (see the module documentation).
#[derive(Debug, Clone)]
pub struct MoveTable {
    /// Per x-y cell, its block in `shapes` and in `rewards`.
    of_cell: Vec<[u32; 2]>,
    shapes: Blocks<XyShape>,
    rewards: Blocks<f32>,
}

impl MoveTable {
    /// An empty table for cells of `per_cell` (state, action) pairs each.
    pub fn new(per_cell: usize) -> Self {
        MoveTable {
            of_cell: Vec::new(),
            shapes: Blocks::new(per_cell),
            rewards: Blocks::new(per_cell),
        }
    }

    /// Add the next x-y cell (in x-y index order) with its shapes and rewards and their
    /// hashes ([`hash_block`]).
    pub fn push(&mut self, shapes: &[XyShape], shape_hash: u64, rewards: &[f32], reward_hash: u64) {
        let s = self.shapes.intern(shapes, shape_hash);
        let r = self.rewards.intern(rewards, reward_hash);
        self.of_cell.push([s, r]);
    }

    /// Drop the indices used while building.
    pub fn freeze(&mut self) {
        self.shapes.freeze();
        self.rewards.freeze();
        self.of_cell.shrink_to_fit();
    }

    /// x-y cells held.
    pub fn cells(&self) -> usize {
        self.of_cell.len()
    }

    /// The shapes and rewards of x-y cell `xy`, `3 · block` each, action major, then lane.
    #[inline(always)]
    pub fn cell(&self, xy: usize) -> (&[XyShape], &[f32]) {
        let [s, r] = self.of_cell[xy];
        (self.shapes.get(s), self.rewards.get(r))
    }

    /// Distinct shape blocks and reward blocks.
    pub fn distinct(&self) -> [usize; 2] {
        [self.shapes.count(), self.rewards.count()]
    }

    /// The shapes of x-y cell `xy`, shared with every cell of the same block, to break a
    /// table in tests of the checks that guard it.
    #[cfg(test)]
    pub fn shapes_mut(&mut self, xy: usize) -> &mut [XyShape] {
        self.shapes.block_mut(self.of_cell[xy][0])
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.of_cell.capacity() * 8 + self.shapes.heap_bytes() + self.rewards.heap_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape(rel: i32, fx: f32, fy: f32) -> XyShape {
        XyShape { rel, fx, fy }
    }

    #[test]
    fn equal_blocks_are_stored_once_and_bits_tell_them_apart() {
        let mut b = Blocks::new(2);
        let a = [shape(1, 0.5, 0.25), shape(-3, 0.0, 1.0)];
        let c = [shape(1, 0.5, 0.25), shape(-3, -0.0, 1.0)];
        let ia = b.intern(&a, hash_block(&a));
        assert_eq!(b.intern(&a, hash_block(&a)), ia);
        // -0.0 == 0.0, but its bits differ: a different block.
        let ic = b.intern(&c, hash_block(&c));
        assert_ne!(ic, ia);
        // A forced collision still compares the contents.
        let d = [shape(2, 0.5, 0.25), shape(-3, 0.0, 1.0)];
        let id = b.intern(&d, hash_block(&a));
        assert_ne!(id, ia);
        assert_eq!(b.count(), 3);
        assert_eq!(b.get(ia), &a);
        assert_eq!(b.get(id), &d);
    }

    #[test]
    fn cells_read_back_their_own_blocks() {
        let mut t = MoveTable::new(3);
        let s0 = [shape(0, 0.0, 0.0); 3];
        let s1 = [shape(4, 0.1, 0.2), shape(0, 0.0, 0.0), shape(-4, 0.3, 0.9)];
        let r0 = [0.0f32; 3];
        let r1 = [0.0f32, -0.5, 0.0];
        for (s, r) in [(&s0, &r0), (&s1, &r0), (&s0, &r1), (&s0, &r0)] {
            t.push(s, hash_block(s), r, hash_block(r));
        }
        t.freeze();
        assert_eq!(t.cells(), 4);
        assert_eq!(t.distinct(), [2, 2]);
        assert_eq!(t.cell(1), (&s1[..], &r0[..]));
        assert_eq!(t.cell(2), (&s0[..], &r1[..]));
        assert_eq!(t.cell(3), (&s0[..], &r0[..]));
    }
}
