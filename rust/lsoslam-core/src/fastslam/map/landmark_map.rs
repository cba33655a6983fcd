//! A particle's landmark map as a persistent tree, shared between particles copy-on-write.
//!
//! Montemerlo et al. (2002, section 4) keep each particle's landmarks in a balanced binary
//! tree so that resampling copies a pointer, not a map, and an update copies only the path
//! to the landmark it changes: O(log M) per update instead of O(M). This is the same idea
//! with 16-way nodes (a persistent vector): leaves hold up to 16 landmarks contiguously, so a
//! small map such as the webmap's 35 landmarks is a root over three leaves, and a
//! 10,000-landmark map is four levels deep.
//!
//! Invariant: every node but the last of its level is full, and slot `i` lives in leaf
//! `i / 16`, entry `i % 16`; cloning a map clones one `Arc`. A write through
//! [`LandmarkMap::get_mut`] copies each node on its path that another map still shares, and
//! nothing else.
//!
//! Spare nodes: resampling drops the maps of the particles not drawn, and the updates after
//! it copy shared nodes; most of the nodes the first frees, the second allocates again, of
//! the same two sizes. [`LandmarkMap::recycle`] keeps the nodes that only the dropped map
//! held (emptied of their children) on a bounded stack of the calling thread, and a copy on
//! write takes its node from there before asking the allocator. A spare leaf is written up to
//! its new `len` and every read of a leaf, `Debug` included, stops at `len`; a spare branch
//! takes all its children anew. So which allocation a node gets changes no result.

use std::cell::RefCell;
use std::mem::{offset_of, size_of};
use std::sync::Arc;

use crate::fastslam::landmark_ekf::Landmark;

const BITS: u32 = 4;
const WIDTH: usize = 1 << BITS;
const MASK: usize = WIDTH - 1;

/// Up to 16 landmarks, inline: with many particles the maps do not fit in cache, and each
/// pointer on the way to a landmark is a likely miss. `len` comes first (`repr(C)`) so that
/// it shares a cache line with the `Arc`'s reference counts just before it, which a write
/// checks: one prefetch covers both.
#[repr(C)]
struct Leaf {
    len: usize,
    items: [Landmark; WIDTH],
}

/// The entries in use only: past `len` a leaf holds filler or, in a spare's memory, another
/// map's landmarks.
impl std::fmt::Debug for Leaf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Leaf")
            .field("len", &self.len)
            .field("items", &&self.items[..self.len])
            .finish()
    }
}

impl Clone for Leaf {
    fn clone(&self) -> Self {
        Self {
            len: self.len,
            items: self.items,
        }
    }

    /// Copies the entries in use only: no read goes past `len`.
    fn clone_from(&mut self, source: &Self) {
        let n = source.len;
        self.len = n;
        self.items[..n].copy_from_slice(&source.items[..n]);
    }
}

/// Up to 16 subtrees. A branch is its own type, not a leaf-sized enum, so the copy of a
/// shared branch on write is 264 bytes, not a leaf's 904. `len` first as in [`Leaf`].
#[derive(Debug, Clone)]
#[repr(C)]
struct Branch {
    len: usize,
    children: [Option<Node>; WIDTH],
}

/// A subtree, shared between maps copy-on-write. Leaves are the nodes at shift 0.
#[derive(Debug, Clone)]
enum Node {
    Leaf(Arc<Leaf>),
    Branch(Arc<Branch>),
}

/// Filler for the unused entries of a new leaf (never read: `len` bounds every access).
const UNUSED: Landmark = Landmark {
    mean: nalgebra::Vector2::new(0.0, 0.0),
    cov: nalgebra::Matrix2::new(0.0, 0.0, 0.0, 0.0),
    evidence: 0.0,
};

fn empty_leaf() -> Node {
    Node::Leaf(Arc::new(Leaf {
        len: 0,
        items: [UNUSED; WIDTH],
    }))
}

fn branch_of(child: Node) -> Node {
    let mut children: [Option<Node>; WIDTH] = Default::default();
    children[0] = Some(child);
    Node::Branch(Arc::new(Branch { len: 1, children }))
}

/// A particle's landmarks, indexed by slot `0..len`.
#[derive(Debug, Clone)]
pub struct LandmarkMap {
    root: Node,
    len: usize,
    /// `BITS` times the number of branch levels above the leaves.
    shift: u32,
}

impl Default for LandmarkMap {
    fn default() -> Self {
        Self {
            root: empty_leaf(),
            len: 0,
            shift: 0,
        }
    }
}

impl LandmarkMap {
    /// An empty map.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of landmarks.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the map holds no landmark.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The landmark in `slot`, if any.
    #[inline]
    pub fn get(&self, slot: usize) -> Option<&Landmark> {
        if slot >= self.len {
            return None;
        }
        let mut node = &self.root;
        let mut shift = self.shift;
        loop {
            match node {
                Node::Branch(branch) => {
                    node = branch.children[digit(slot, shift)].as_ref()?;
                    shift -= BITS;
                }
                Node::Leaf(leaf) => {
                    let k = slot & MASK;
                    return (k < leaf.len).then(|| &leaf.items[k]);
                }
            }
        }
    }

    /// The landmark in `slot` for writing; copies the nodes on its path that other maps
    /// share. Panics if `slot >= len` (like a slice).
    #[inline]
    pub fn get_mut(&mut self, slot: usize) -> &mut Landmark {
        assert!(
            slot < self.len,
            "slot {slot} out of range for {} landmarks",
            self.len
        );
        let mut node = &mut self.root;
        let mut shift = self.shift;
        loop {
            match node {
                Node::Branch(branch) => {
                    match &mut make_mut(branch, &SPARE_BRANCHES).children[digit(slot, shift)] {
                        Some(child) => node = child,
                        None => panic!("slot {slot}: missing node (map invariant broken)"),
                    }
                    shift -= BITS;
                }
                Node::Leaf(leaf) => return &mut make_mut(leaf, &SPARE_LEAVES).items[slot & MASK],
            }
        }
    }

    /// Appends a landmark in slot `len`.
    pub fn push(&mut self, landmark: Landmark) {
        let slot = self.len;
        // The tree is full when slot needs a digit above the root's.
        if slot > 0 && (slot >> self.shift) >= WIDTH {
            let old = std::mem::replace(&mut self.root, empty_leaf());
            self.root = branch_of(old);
            self.shift += BITS;
        }
        let mut node = &mut self.root;
        let mut shift = self.shift;
        loop {
            match node {
                Node::Branch(branch) => {
                    let branch = Arc::make_mut(branch);
                    let k = digit(slot, shift);
                    if k == branch.len {
                        branch.children[k] = Some(empty_path(shift - BITS));
                        branch.len += 1;
                    }
                    match &mut branch.children[k] {
                        Some(child) => node = child,
                        None => panic!("slot {slot}: missing node (map invariant broken)"),
                    }
                    shift -= BITS;
                }
                Node::Leaf(leaf) => {
                    let leaf = Arc::make_mut(leaf);
                    leaf.items[leaf.len] = landmark;
                    leaf.len += 1;
                    break;
                }
            }
        }
        self.len += 1;
    }

    /// The landmarks in slot order.
    pub fn iter(&self) -> impl Iterator<Item = &Landmark> + '_ {
        let mut leaves = Vec::with_capacity(self.len.div_ceil(WIDTH));
        collect_leaves(&self.root, &mut leaves);
        leaves.into_iter().flat_map(|leaf| leaf.iter())
    }

    /// Keeps the landmarks for which `keep` is true, in order (renumbering the slots).
    pub fn retain(&mut self, mut keep: impl FnMut(&Landmark) -> bool) {
        let kept: Vec<Landmark> = self.iter().filter(|lm| keep(lm)).copied().collect();
        *self = kept.into_iter().collect();
    }

    /// The landmarks as a vector.
    pub fn to_vec(&self) -> Vec<Landmark> {
        self.iter().copied().collect()
    }

    /// Asks the processor to start loading what a read or write of `slot` will touch in the
    /// node `levels` below the root (0: the root): the line or two of its entry for `slot`
    /// and its first line (`len`, and usually the reference counts a write checks). The
    /// nodes above it are read, so call it with growing `levels` a few particles ahead of
    /// the particle that uses the slot, each level once the one above has had time to arrive.
    #[inline]
    pub fn prefetch(&self, slot: usize, levels: u32) {
        if let Some(target) = self.prefetch_target(slot, levels) {
            prefetch_line(target.head);
            prefetch_line(target.entry);
            prefetch_line(target.entry.wrapping_add(target.entry_len - 1));
        }
    }

    /// What [`LandmarkMap::prefetch`] asks for; `None` when the path ends above `levels`.
    /// The addresses come from the node's address and type, which its parent holds: the
    /// node itself is not read (it is what is being prefetched).
    fn prefetch_target(&self, slot: usize, levels: u32) -> Option<PrefetchTarget> {
        let mut node = &self.root;
        let mut shift = self.shift;
        for _ in 0..levels {
            match node {
                Node::Branch(branch) => {
                    node = branch.children[digit(slot, shift)].as_ref()?;
                    shift = shift.checked_sub(BITS)?;
                }
                Node::Leaf(_) => return None,
            }
        }
        // (node address, offset of `len`, offset of the entries, size of one entry)
        let (base, head, entries, entry_len) = match node {
            Node::Leaf(leaf) => (
                Arc::as_ptr(leaf).cast::<u8>(),
                offset_of!(Leaf, len),
                offset_of!(Leaf, items),
                size_of::<Landmark>(),
            ),
            Node::Branch(branch) => (
                Arc::as_ptr(branch).cast::<u8>(),
                offset_of!(Branch, len),
                offset_of!(Branch, children),
                size_of::<Option<Node>>(),
            ),
        };
        // Each address is a field of the live node, so it is in bounds of its allocation.
        Some(PrefetchTarget {
            head: base.wrapping_add(head),
            entry: base.wrapping_add(entries + digit(slot, shift) * entry_len),
            entry_len,
        })
    }

    /// Drops the map, keeping the nodes that no other map holds as this thread's spares
    /// (up to [`SPARES`] of each kind; the others are freed). Resampling drops the maps of
    /// the particles not drawn this way.
    pub(crate) fn recycle(self) {
        recycle_node(self.root);
    }

    /// Whether two maps share their whole storage (a clone that neither has written to).
    pub fn shares_storage_with(&self, other: &Self) -> bool {
        match (&self.root, &other.root) {
            (Node::Leaf(a), Node::Leaf(b)) => Arc::ptr_eq(a, b),
            (Node::Branch(a), Node::Branch(b)) => Arc::ptr_eq(a, b),
            _ => false,
        }
    }
}

/// The cache lines a read or write of one slot touches in one node: its first field and the
/// entry for the slot.
struct PrefetchTarget {
    head: *const u8,
    entry: *const u8,
    entry_len: usize,
}

/// A hint to load the cache line holding `p`.
#[inline]
#[allow(unsafe_code)]
fn prefetch_line(p: *const u8) {
    #[cfg(all(target_arch = "x86_64", target_feature = "sse"))]
    // SAFETY: `_mm_prefetch` needs SSE, which the cfg above makes the compiler check, and it
    // neither faults nor reads into the program, whatever `p` is; the callers pass addresses
    // inside a live node.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p.cast::<i8>())
    };
    #[cfg(not(all(target_arch = "x86_64", target_feature = "sse")))]
    let _ = p;
}

/// The most spare nodes of each kind a thread keeps: 3.6 MB of leaves and 1.1 MB of
/// branches. On the webmap (two loops, FastSLAM 2.0, one thread) a resampling of 1,000
/// particles yields about 650 spares (leaves and branches together) and every copy on write
/// takes one; one of 10,000 yields about 6,500, those beyond the cap are freed, and 95% of
/// the copies still find a spare.
const SPARES: usize = 4096;

thread_local! {
    static SPARE_LEAVES: RefCell<Vec<Arc<Leaf>>> = const { RefCell::new(Vec::new()) };
    static SPARE_BRANCHES: RefCell<Vec<Arc<Branch>>> = const { RefCell::new(Vec::new()) };
}

type Spares<T> = std::thread::LocalKey<RefCell<Vec<Arc<T>>>>;

/// [`Arc::make_mut`], with the copy of a shared node written into one of this thread's
/// spares when it has one.
#[inline]
fn make_mut<'a, T: Clone>(node: &'a mut Arc<T>, spares: &'static Spares<T>) -> &'a mut T {
    if Arc::get_mut(node).is_none() {
        if let Some(mut spare) = spares.with_borrow_mut(Vec::pop) {
            // A spare is unique: it was kept only after `Arc::get_mut` succeeded on it.
            if let Some(copy) = Arc::get_mut(&mut spare) {
                copy.clone_from(&**node);
                *node = spare;
            } else {
                debug_assert!(false, "a spare node is shared");
            }
        }
    }
    Arc::make_mut(node)
}

/// Drops `node`, keeping it (and, for a branch, the children it alone held) as a spare when
/// no other map holds it.
fn recycle_node(node: Node) {
    match node {
        Node::Leaf(mut leaf) => {
            if Arc::get_mut(&mut leaf).is_some() {
                keep_spare(leaf, &SPARE_LEAVES);
            }
        }
        Node::Branch(mut branch) => {
            if let Some(b) = Arc::get_mut(&mut branch) {
                // Emptied, so that a spare holds no other node alive.
                for child in b.children.iter_mut() {
                    if let Some(c) = child.take() {
                        recycle_node(c);
                    }
                }
                keep_spare(branch, &SPARE_BRANCHES);
            }
        }
    }
}

/// Puts a unique node on this thread's spares, or frees it when they are full.
fn keep_spare<T>(node: Arc<T>, spares: &'static Spares<T>) {
    spares.with_borrow_mut(|s| {
        if s.len() < SPARES {
            s.push(node);
        }
    });
}

/// The entry for `slot` in a node at `shift`: its base-16 digit there.
#[inline]
fn digit(slot: usize, shift: u32) -> usize {
    (slot >> shift) & MASK
}

/// A chain of single-child branches ending in an empty leaf, `shift / BITS` branches deep.
fn empty_path(shift: u32) -> Node {
    let mut node = empty_leaf();
    for _ in 0..shift / BITS {
        node = branch_of(node);
    }
    node
}

fn collect_leaves<'a>(node: &'a Node, out: &mut Vec<&'a [Landmark]>) {
    match node {
        Node::Leaf(leaf) => out.push(&leaf.items[..leaf.len]),
        Node::Branch(branch) => branch.children[..branch.len]
            .iter()
            .flatten()
            .for_each(|c| collect_leaves(c, out)),
    }
}

impl std::ops::Index<usize> for LandmarkMap {
    type Output = Landmark;
    #[inline]
    fn index(&self, slot: usize) -> &Landmark {
        match self.get(slot) {
            Some(lm) => lm,
            None => panic!("slot {slot} out of range for {} landmarks", self.len),
        }
    }
}

impl PartialEq for LandmarkMap {
    fn eq(&self, other: &Self) -> bool {
        self.len == other.len && self.iter().eq(other.iter())
    }
}

impl FromIterator<Landmark> for LandmarkMap {
    fn from_iter<I: IntoIterator<Item = Landmark>>(iter: I) -> Self {
        let mut map = Self::new();
        map.extend(iter);
        map
    }
}

impl Extend<Landmark> for LandmarkMap {
    fn extend<I: IntoIterator<Item = Landmark>>(&mut self, iter: I) {
        for lm in iter {
            self.push(lm);
        }
    }
}

impl From<Vec<Landmark>> for LandmarkMap {
    fn from(landmarks: Vec<Landmark>) -> Self {
        landmarks.into_iter().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Point;
    use nalgebra::Matrix2;

    fn lm(k: usize) -> Landmark {
        Landmark::new(Point::new(k as f64, -(k as f64)), Matrix2::identity())
    }

    #[test]
    fn behaves_as_a_vector_across_levels() {
        for n in [0, 1, 15, 16, 17, 35, 255, 256, 257, 5000] {
            let map: LandmarkMap = (0..n).map(lm).collect();
            assert_eq!(map.len(), n);
            assert_eq!(map.iter().count(), n);
            for (k, l) in map.iter().enumerate() {
                assert_eq!(*l, lm(k));
                assert_eq!(map[k], lm(k));
            }
            assert!(map.get(n).is_none());
        }
    }

    /// Every node of a map, in depth-first order, by address.
    fn nodes(node: &Node, out: &mut Vec<*const u8>) {
        match node {
            Node::Leaf(leaf) => out.push(Arc::as_ptr(leaf).cast()),
            Node::Branch(branch) => {
                out.push(Arc::as_ptr(branch).cast());
                branch.children.iter().flatten().for_each(|c| nodes(c, out));
            }
        }
    }

    fn all_nodes(map: &LandmarkMap) -> Vec<*const u8> {
        let mut out = Vec::new();
        nodes(&map.root, &mut out);
        out
    }

    /// The nodes from the root along `slot`'s digits, as far as they exist.
    fn path(map: &LandmarkMap, slot: usize) -> Vec<&Node> {
        let mut out = vec![&map.root];
        let mut shift = map.shift;
        while let Some(Node::Branch(branch)) = out.last() {
            match &branch.children[(slot >> shift) & MASK] {
                Some(child) => out.push(child),
                None => break,
            }
            shift -= BITS;
        }
        out
    }

    #[test]
    fn a_write_copies_only_its_path_and_leaves_the_clone_alone() {
        let original: LandmarkMap = (0..10_000).map(lm).collect();
        let depth = (original.shift / BITS) as usize;
        let mut copy = original.clone();
        assert!(copy.shares_storage_with(&original));
        copy.get_mut(4321).mean = Point::new(7.0, 7.0);
        assert!(!copy.shares_storage_with(&original));
        assert_eq!(original[4321], lm(4321));
        assert_eq!(copy[4321].mean, Point::new(7.0, 7.0));
        // Exactly the root-to-leaf path of the written slot is new.
        let before = all_nodes(&original);
        let after = all_nodes(&copy);
        assert_eq!(after.len(), before.len());
        let new: Vec<_> = after.iter().filter(|p| !before.contains(p)).collect();
        assert_eq!(new.len(), depth + 1);
        // The path is now the copy's own: further writes to it copy nothing.
        copy.get_mut(4320).evidence = 3.0;
        assert_eq!(all_nodes(&copy), after);
        // A push on a shared clone leaves the original as it was.
        let mut grown = original.clone();
        grown.push(lm(10_000));
        assert_eq!((original.len(), grown.len()), (10_000, 10_001));
        assert_eq!(original.to_vec(), (0..10_000).map(lm).collect::<Vec<_>>());
        assert_eq!(grown[10_000], lm(10_000));
        assert_eq!(grown.iter().count(), 10_001);
    }

    /// The nodes a dropped map alone held become this thread's spares, emptied, and the next
    /// copies on write take them: the same addresses, written over whole (no entry or child
    /// of the recycled map shows through), and the maps that shared the rest intact.
    #[test]
    fn a_recycled_map_lends_its_own_nodes_to_the_next_copies() {
        let base: LandmarkMap = (0..300).map(lm).collect();
        let mut dropped = base.clone();
        dropped.get_mut(5).mean = Point::new(99.0, 99.0);
        let own: Vec<*const u8> = path(&dropped, 5).iter().map(|n| address(n)).collect();
        assert_eq!(own.len(), 3);
        let shared = base.clone();
        dropped.recycle();
        assert_eq!(base.to_vec(), (0..300).map(lm).collect::<Vec<_>>());
        assert!(shared.shares_storage_with(&base));
        let mut next = base.clone();
        next.get_mut(290).evidence = 2.0;
        let mut reused: Vec<*const u8> = path(&next, 290).iter().map(|n| address(n)).collect();
        let mut expected = own.clone();
        reused.sort();
        expected.sort();
        assert_eq!(reused, expected);
        // The reused leaf holds leaf 18's entries, the reused branches their children; its
        // old entry 5 (99, 99) shows nowhere, not even in `Debug`.
        let mut want: Vec<Landmark> = (0..300).map(lm).collect();
        want[290].evidence = 2.0;
        assert_eq!(next.to_vec(), want);
        let fresh: LandmarkMap = want.iter().copied().collect();
        assert_eq!(format!("{next:?}"), format!("{fresh:?}"));
        // Spares spent: the next copy is a new allocation.
        let mut third = base.clone();
        third.get_mut(100).evidence = 1.0;
        assert!(path(&third, 100).iter().all(|n| !own.contains(&address(n))));
        // A map that shares its root recycles nothing.
        let before = SPARE_BRANCHES.with_borrow(Vec::len) + SPARE_LEAVES.with_borrow(Vec::len);
        base.clone().recycle();
        let after = SPARE_BRANCHES.with_borrow(Vec::len) + SPARE_LEAVES.with_borrow(Vec::len);
        assert_eq!(before, after);
    }

    fn address(node: &Node) -> *const u8 {
        match node {
            Node::Leaf(leaf) => Arc::as_ptr(leaf).cast(),
            Node::Branch(branch) => Arc::as_ptr(branch).cast(),
        }
    }

    /// The addresses a prefetch computes from a node's address and type are those a read or
    /// write goes through, at every level: the node's `len` and its entry for the slot (the
    /// landmark itself at the leaves, the child pointer above); `None` once the path ends.
    #[test]
    fn prefetch_targets_the_entry_a_read_touches() {
        for n in [1, 17, 256, 257, 300, 4096, 4097, 5000] {
            let map: LandmarkMap = (0..n).map(lm).collect();
            let depth = map.shift / BITS;
            for slot in [
                0,
                1,
                15,
                16,
                17,
                255,
                256,
                299,
                300,
                4095,
                4096,
                4999,
                70_000,
                usize::MAX,
            ] {
                let nodes = path(&map, slot);
                for levels in 0..=depth + 1 {
                    let Some(target) = map.prefetch_target(slot, levels) else {
                        assert!(
                            levels as usize >= nodes.len(),
                            "n {n} slot {slot} level {levels}"
                        );
                        continue;
                    };
                    let shift = map.shift - BITS * levels;
                    let digit = (slot >> shift) & MASK;
                    let (head, entry, len): (*const usize, *const u8, usize) =
                        match nodes[levels as usize] {
                            Node::Leaf(leaf) => (
                                &leaf.len,
                                (&leaf.items[digit] as *const Landmark).cast(),
                                size_of::<Landmark>(),
                            ),
                            Node::Branch(branch) => (
                                &branch.len,
                                (&branch.children[digit] as *const Option<Node>).cast(),
                                size_of::<Option<Node>>(),
                            ),
                        };
                    assert_eq!(
                        target.head,
                        head.cast::<u8>(),
                        "n {n} slot {slot} level {levels}"
                    );
                    assert_eq!(target.entry, entry, "n {n} slot {slot} level {levels}");
                    assert_eq!(target.entry_len, len);
                    if levels == depth && slot < n {
                        let landmark: *const Landmark = &map[slot];
                        assert_eq!(target.entry, landmark.cast::<u8>());
                    }
                    map.prefetch(slot, levels);
                }
            }
        }
    }

    #[test]
    fn retain_renumbers_in_order() {
        let mut map: LandmarkMap = (0..40).map(lm).collect();
        map.retain(|l| (l.mean.x as usize) % 3 != 0);
        let expected: Vec<Landmark> = (0..40).filter(|k| k % 3 != 0).map(lm).collect();
        assert_eq!(map.to_vec(), expected);
        map.push(lm(99));
        assert_eq!(map[expected.len()], lm(99));
    }
}
