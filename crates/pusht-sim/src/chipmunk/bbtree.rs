//! Chipmunk's `cpBBTree` broad phase for the seven Push-T shapes, kept only for its visiting order.
//!
//! The order in which Chipmunk finds colliding shape pairs is the order in which its sequential
//! impulse solver visits the contacts, and with two or more simultaneous contacts (block against a
//! wall while pushed, agent in the T's concave corner) that order changes the result. The order
//! comes from the dynamic AABB tree: leaves with velocity-fattened boxes, re-inserted by a
//! surface-area heuristic when a shape leaves its box, per-leaf pair lists, and a traversal that
//! queries the static tree first. This module reproduces `cpBBTree.c` (Chipmunk 7.0.3 as shipped
//! with pymunk 6.11.1) for this world: four static walls (shape ids 0–3) and the agent (4), bar (5)
//! and stem (6), inserted in gym-pusht's `_setup` order. The shape boxes themselves are exact.

/// Number of leaves (4 walls, agent, bar, stem).
const LEAVES: usize = 7;
/// Node slots: 7 leaves plus at most 5 internal nodes in the two trees, with slack.
const NODES: usize = 16;
/// Pair slots: at most 3 dynamic–dynamic plus 12 static–dynamic pairs, with slack.
const PAIRS: usize = 24;
const NONE: u8 = u8::MAX;

/// Chipmunk's `cpBB`: left, bottom, right, top (here y grows downwards; the names are Chipmunk's).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct BB {
    pub l: f64,
    pub b: f64,
    pub r: f64,
    pub t: f64,
}

#[inline]
fn fmin(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}
#[inline]
fn fmax(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

impl BB {
    pub fn intersects(&self, o: &BB) -> bool {
        self.l <= o.r && o.l <= self.r && self.b <= o.t && o.b <= self.t
    }
    fn contains(&self, o: &BB) -> bool {
        self.l <= o.l && self.r >= o.r && self.b <= o.b && self.t >= o.t
    }
    fn area(&self) -> f64 {
        (self.r - self.l) * (self.t - self.b)
    }
    fn merged_area(&self, o: &BB) -> f64 {
        (fmax(self.r, o.r) - fmin(self.l, o.l)) * (fmax(self.t, o.t) - fmin(self.b, o.b))
    }
    fn merge(&self, o: &BB) -> BB {
        BB {
            l: fmin(self.l, o.l),
            b: fmin(self.b, o.b),
            r: fmax(self.r, o.r),
            t: fmax(self.t, o.t),
        }
    }
    fn proximity(&self, o: &BB) -> f64 {
        (self.l + self.r - o.l - o.r).abs() + (self.b + self.t - o.b - o.t).abs()
    }
    /// `GetBB` of the dynamic tree: the box fattened by 10 % of its size and by 0.1 s of motion.
    fn fattened(&self, v: [f64; 2]) -> BB {
        let coef = f64::from(0.1f32);
        let x = (self.r - self.l) * coef;
        let y = (self.t - self.b) * coef;
        let v = [v[0] * coef, v[1] * coef];
        BB {
            l: self.l + fmin(-x, v[0]),
            b: self.b + fmin(-y, v[1]),
            r: self.r + fmax(x, v[0]),
            t: self.t + fmax(y, v[1]),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Node {
    /// Shape id for a leaf, `NONE` for an internal node.
    obj: u8,
    bb: BB,
    parent: u8,
    a: u8,
    b: u8,
    stamp: u64,
    /// Head of the leaf's pair list.
    pairs: u8,
}

const EMPTY_NODE: Node = Node {
    obj: NONE,
    bb: BB {
        l: 0.0,
        b: 0.0,
        r: 0.0,
        t: 0.0,
    },
    parent: NONE,
    a: NONE,
    b: NONE,
    stamp: 0,
    pairs: NONE,
};

#[derive(Clone, Copy, Debug, PartialEq)]
struct Thread {
    prev: u8,
    leaf: u8,
    next: u8,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Pair {
    a: Thread,
    b: Thread,
    /// The narrow phase's cached GJK simplex (`cpCollisionID`), 0 for a new pair.
    id: u32,
}

const EMPTY_THREAD: Thread = Thread {
    prev: NONE,
    leaf: NONE,
    next: NONE,
};

/// The static and dynamic trees of one Chipmunk space.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct BBTree {
    nodes: [Node; NODES],
    free_nodes: [u8; NODES],
    n_free_nodes: usize,
    pairs: [Pair; PAIRS],
    free_pairs: [u8; PAIRS],
    n_free_pairs: usize,
    /// Leaf node of each shape id.
    leaf: [u8; LEAVES],
    static_root: u8,
    root: u8,
    /// The dynamic (master) tree's stamp.
    stamp: u64,
}

/// Shape ids as gym-pusht creates them: walls 0–3, then agent, bar, stem.
pub(crate) const AGENT: u8 = 4;
pub(crate) const BAR: u8 = 5;
pub(crate) const STEM: u8 = 6;

impl BBTree {
    /// The trees right after gym-pusht's `_setup`: walls inserted into the static tree, then the
    /// agent at (256, 400) and the block at (256, 300), angle 0, at rest, into the dynamic tree.
    pub fn new(wall_bbs: &[BB; 4], agent_bb: BB, bar_bb: BB, stem_bb: BB) -> Self {
        let mut t = Self {
            nodes: [EMPTY_NODE; NODES],
            free_nodes: [0; NODES],
            n_free_nodes: 0,
            pairs: [Pair {
                a: EMPTY_THREAD,
                b: EMPTY_THREAD,
                id: 0,
            }; PAIRS],
            free_pairs: [0; PAIRS],
            n_free_pairs: 0,
            leaf: [NONE; LEAVES],
            static_root: NONE,
            root: NONE,
            stamp: 0,
        };
        // Free lists are stacks: pop from the end, lowest index first (identity is irrelevant).
        for i in 0..NODES {
            t.free_nodes[i] = (NODES - 1 - i) as u8;
        }
        t.n_free_nodes = NODES;
        for i in 0..PAIRS {
            t.free_pairs[i] = (PAIRS - 1 - i) as u8;
        }
        t.n_free_pairs = PAIRS;
        for (id, bb) in wall_bbs.iter().enumerate() {
            t.insert_static(id as u8, *bb);
        }
        for (id, bb) in [(AGENT, agent_bb), (BAR, bar_bb), (STEM, stem_bb)] {
            t.insert_dynamic(id, bb.fattened([0.0; 2]));
        }
        t
    }

    fn node_alloc(&mut self) -> u8 {
        self.n_free_nodes -= 1;
        self.free_nodes[self.n_free_nodes]
    }
    fn node_recycle(&mut self, n: u8) {
        self.nodes[n as usize] = EMPTY_NODE;
        self.free_nodes[self.n_free_nodes] = n;
        self.n_free_nodes += 1;
    }
    fn pair_alloc(&mut self) -> u8 {
        self.n_free_pairs -= 1;
        self.free_pairs[self.n_free_pairs]
    }
    fn pair_recycle(&mut self, p: u8) {
        self.free_pairs[self.n_free_pairs] = p;
        self.n_free_pairs += 1;
    }

    #[inline]
    fn n(&self, i: u8) -> &Node {
        &self.nodes[i as usize]
    }
    #[inline]
    fn nm(&mut self, i: u8) -> &mut Node {
        &mut self.nodes[i as usize]
    }
    #[inline]
    fn is_leaf(&self, i: u8) -> bool {
        self.n(i).obj != NONE
    }
    fn set_a(&mut self, node: u8, v: u8) {
        self.nm(node).a = v;
        self.nm(v).parent = node;
    }
    fn set_b(&mut self, node: u8, v: u8) {
        self.nm(node).b = v;
        self.nm(v).parent = node;
    }
    fn node_new(&mut self, a: u8, b: u8) -> u8 {
        let n = self.node_alloc();
        let bb = self.n(a).bb.merge(&self.n(b).bb);
        *self.nm(n) = Node {
            obj: NONE,
            bb,
            parent: NONE,
            a: NONE,
            b: NONE,
            stamp: 0,
            pairs: NONE,
        };
        self.set_a(n, a);
        self.set_b(n, b);
        n
    }
    fn other(&self, node: u8, child: u8) -> u8 {
        if self.n(node).a == child {
            self.n(node).b
        } else {
            self.n(node).a
        }
    }
    fn replace_child(&mut self, parent: u8, child: u8, value: u8) {
        if self.n(parent).a == child {
            self.node_recycle(child);
            self.set_a(parent, value);
        } else {
            self.node_recycle(child);
            self.set_b(parent, value);
        }
        let mut node = parent;
        while node != NONE {
            let (a, b) = (self.n(node).a, self.n(node).b);
            let bb = self.n(a).bb.merge(&self.n(b).bb);
            self.nm(node).bb = bb;
            node = self.n(node).parent;
        }
    }

    fn subtree_insert(&mut self, subtree: u8, leaf: u8) -> u8 {
        if subtree == NONE {
            leaf
        } else if self.is_leaf(subtree) {
            self.node_new(leaf, subtree)
        } else {
            let (a, b) = (self.n(subtree).a, self.n(subtree).b);
            let lbb = self.n(leaf).bb;
            let mut cost_a = self.n(b).bb.area() + self.n(a).bb.merged_area(&lbb);
            let mut cost_b = self.n(a).bb.area() + self.n(b).bb.merged_area(&lbb);
            if cost_a == cost_b {
                cost_a = self.n(a).bb.proximity(&lbb);
                cost_b = self.n(b).bb.proximity(&lbb);
            }
            if cost_b < cost_a {
                let nb = self.subtree_insert(b, leaf);
                self.set_b(subtree, nb);
            } else {
                let na = self.subtree_insert(a, leaf);
                self.set_a(subtree, na);
            }
            let bb = self.n(subtree).bb.merge(&lbb);
            self.nm(subtree).bb = bb;
            subtree
        }
    }

    fn subtree_remove(&mut self, subtree: u8, leaf: u8) -> u8 {
        if leaf == subtree {
            NONE
        } else {
            let parent = self.n(leaf).parent;
            if parent == subtree {
                let other = self.other(subtree, leaf);
                let gp = self.n(subtree).parent;
                self.nm(other).parent = gp;
                self.node_recycle(subtree);
                other
            } else {
                let gp = self.n(parent).parent;
                let other = self.other(parent, leaf);
                self.replace_child(gp, parent, other);
                subtree
            }
        }
    }

    // Pair threads: the `a` thread belongs to pair.a.leaf, the `b` thread to pair.b.leaf.
    fn thread_mut(&mut self, pair: u8, leaf: u8) -> &mut Thread {
        let p = &mut self.pairs[pair as usize];
        if p.a.leaf == leaf { &mut p.a } else { &mut p.b }
    }

    fn thread_unlink(&mut self, th: Thread) {
        if th.next != NONE {
            self.thread_mut(th.next, th.leaf).prev = th.prev;
        }
        if th.prev != NONE {
            self.thread_mut(th.prev, th.leaf).next = th.next;
        } else {
            self.nm(th.leaf).pairs = th.next;
        }
    }

    fn pairs_clear(&mut self, leaf: u8) {
        let mut pair = self.n(leaf).pairs;
        self.nm(leaf).pairs = NONE;
        while pair != NONE {
            let p = self.pairs[pair as usize];
            let next = if p.a.leaf == leaf {
                self.thread_unlink(p.b);
                p.a.next
            } else {
                self.thread_unlink(p.a);
                p.b.next
            };
            self.pair_recycle(pair);
            pair = next;
        }
    }

    fn pair_insert(&mut self, a: u8, b: u8) {
        let (next_a, next_b) = (self.n(a).pairs, self.n(b).pairs);
        let pair = self.pair_alloc();
        self.pairs[pair as usize] = Pair {
            a: Thread {
                prev: NONE,
                leaf: a,
                next: next_a,
            },
            b: Thread {
                prev: NONE,
                leaf: b,
                next: next_b,
            },
            id: 0,
        };
        self.nm(a).pairs = pair;
        self.nm(b).pairs = pair;
        if next_a != NONE {
            self.thread_mut(next_a, a).prev = pair;
        }
        if next_b != NONE {
            self.thread_mut(next_b, b).prev = pair;
        }
    }

    /// `MarkLeafQuery`: pairs `leaf` with the leaves of `subtree` whose boxes overlap it; for
    /// `left == false` also reports them (`visit`).
    fn mark_leaf_query<F: FnMut(u8, u8, u8)>(
        &mut self,
        subtree: u8,
        leaf: u8,
        left: bool,
        visit: &mut F,
    ) {
        if !self.n(leaf).bb.intersects(&self.n(subtree).bb) {
            return;
        }
        if self.is_leaf(subtree) {
            if left {
                self.pair_insert(leaf, subtree);
            } else {
                if self.n(subtree).stamp < self.n(leaf).stamp {
                    self.pair_insert(subtree, leaf);
                }
                // A new pair: the narrow phase starts without a cached simplex.
                visit(self.n(leaf).obj, self.n(subtree).obj, NONE);
            }
        } else {
            let (a, b) = (self.n(subtree).a, self.n(subtree).b);
            self.mark_leaf_query(a, leaf, left, visit);
            self.mark_leaf_query(b, leaf, left, visit);
        }
    }

    fn mark_leaf<F: FnMut(u8, u8, u8)>(&mut self, leaf: u8, with_static: bool, visit: &mut F) {
        if self.n(leaf).stamp == self.stamp {
            if with_static && self.static_root != NONE {
                self.mark_leaf_query(self.static_root, leaf, false, visit);
            }
            let mut node = leaf;
            while self.n(node).parent != NONE {
                let parent = self.n(node).parent;
                if node == self.n(parent).a {
                    let b = self.n(parent).b;
                    self.mark_leaf_query(b, leaf, true, visit);
                } else {
                    let a = self.n(parent).a;
                    self.mark_leaf_query(a, leaf, false, visit);
                }
                node = parent;
            }
        } else {
            let mut pair = self.n(leaf).pairs;
            while pair != NONE {
                let p = self.pairs[pair as usize];
                if p.b.leaf == leaf {
                    visit(self.n(p.a.leaf).obj, self.n(leaf).obj, pair);
                    pair = p.b.next;
                } else {
                    pair = p.a.next;
                }
            }
        }
    }

    fn mark_subtree<F: FnMut(u8, u8, u8)>(&mut self, subtree: u8, visit: &mut F) {
        if self.is_leaf(subtree) {
            self.mark_leaf(subtree, true, visit);
        } else {
            let (a, b) = (self.n(subtree).a, self.n(subtree).b);
            self.mark_subtree(a, visit);
            self.mark_subtree(b, visit);
        }
    }

    fn new_leaf(&mut self, id: u8, bb: BB) -> u8 {
        let n = self.node_alloc();
        *self.nm(n) = Node {
            obj: id,
            bb,
            parent: NONE,
            a: NONE,
            b: NONE,
            stamp: 0,
            pairs: NONE,
        };
        self.leaf[id as usize] = n;
        n
    }

    /// `cpBBTreeInsert` into the static tree (its stamps are the dynamic tree's).
    fn insert_static(&mut self, id: u8, bb: BB) {
        let leaf = self.new_leaf(id, bb);
        self.static_root = self.subtree_insert(self.static_root, leaf);
        self.nm(leaf).stamp = self.stamp;
        // LeafAddPairs against the dynamic tree.
        if self.root != NONE {
            self.mark_leaf_query(self.root, leaf, true, &mut |_, _, _| {});
        }
        self.stamp += 1;
    }

    /// `cpBBTreeInsert` into the dynamic tree, `bb` already fattened.
    fn insert_dynamic(&mut self, id: u8, bb: BB) {
        let leaf = self.new_leaf(id, bb);
        self.root = self.subtree_insert(self.root, leaf);
        self.nm(leaf).stamp = self.stamp;
        self.mark_leaf(leaf, true, &mut |_, _, _| {});
        self.stamp += 1;
    }

    /// `LeafUpdate`: re-inserts the leaf of `id` if its shape box `bb` left the fattened box.
    fn leaf_update(&mut self, id: u8, bb: BB, v: [f64; 2]) {
        let leaf = self.leaf[id as usize];
        if !self.n(leaf).bb.contains(&bb) {
            self.nm(leaf).bb = bb.fattened(v);
            let root = self.subtree_remove(self.root, leaf);
            self.root = self.subtree_insert(root, leaf);
            self.pairs_clear(leaf);
            self.nm(leaf).stamp = self.stamp;
        }
    }

    /// The cached GJK simplex of pair slot `pair` (as reported to `visit`); 0 for `NONE`.
    pub fn pair_id(&self, pair: u8) -> u32 {
        if pair == NONE {
            0
        } else {
            self.pairs[pair as usize].id
        }
    }

    /// Stores the narrow phase's simplex for pair slot `pair` (`NONE`: a new pair, not stored,
    /// as `MarkLeafQuery` discards it).
    pub fn set_pair_id(&mut self, pair: u8, id: u32) {
        if pair != NONE {
            self.pairs[pair as usize].id = id;
        }
    }

    /// `cpBBTreeReindexQuery`: updates the dynamic leaves (in `cpHashSet` order of the shape ids
    /// 4, 5, 6 in a 5-bin table: bar, stem, agent) and reports every candidate pair in Chipmunk's
    /// order, with the pair slot that caches the narrow phase's simplex (`NONE` for a pair found
    /// anew). `bbs` are the current shape boxes and `vels` the body velocities of agent, bar, stem.
    pub fn reindex_query<F: FnMut(u8, u8, u8)>(
        &mut self,
        bbs: [BB; 3],
        vels: [[f64; 2]; 3],
        visit: &mut F,
    ) {
        for id in [BAR, STEM, AGENT] {
            let k = (id - AGENT) as usize;
            self.leaf_update(id, bbs[k], vels[k]);
        }
        let root = self.root;
        self.mark_subtree(root, visit);
        self.stamp += 1;
    }
}
