//! The reference's tie order (orion-reference.md §4.6): its Dijkstra variants take the first
//! minimum in the iteration order of a Python set of coordinate tuples. The emulated CPython
//! tuple hash and set layout are checked against values printed by CPython 3.11.

use orion_sim::graph::{dijkstra_ties, dijkstra_until, py_tuple_hash, python_set_slots, NodeKey, TieBreak};
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

/// Iteration order (as indices into `keys`) of the emulated set.
fn iteration_order(keys: &[NodeKey]) -> Vec<usize> {
    let slots = python_set_slots(keys);
    let mut idx: Vec<usize> = (0..keys.len()).collect();
    idx.sort_by_key(|&i| slots[i]);
    idx
}

#[test]
fn tuple_hash_matches_cpython() {
    // hash((148.0, 68.0)) and hash((-4.0, -4.0)) in CPython 3.11 (64-bit).
    assert_eq!(py_tuple_hash((37, 17)) as i64, -1601065699072137710);
    assert_eq!(py_tuple_hash((-1, -1)) as i64, 9047816064206238837);
}

#[test]
fn set_order_matches_cpython() {
    // `s = set(); for x in range(-3, 7): for y in range(-2, 5): s.add((4.0*x, 4.0*y))`,
    // then the positions of list(s) in the insertion list (CPython 3.11).
    let keys: Vec<NodeKey> = (-3..7).flat_map(|x| (-2..5).map(move |y| (x, y))).collect();
    let want = [
        45, 3, 30, 60, 48, 6, 33, 37, 22, 7, 40, 64, 25, 49, 52, 10, 56, 14, 67, 17, 2, 55, 13, 59, 20, 44, 5, 29, 62,
        47, 32, 36, 63, 21, 9, 39, 66, 24, 27, 51, 12, 16, 69, 1, 54, 58, 19, 43, 4, 28, 61, 35, 46, 31, 34, 38, 23, 8,
        41, 65, 26, 50, 11, 15, 68, 42, 0, 53, 57, 18,
    ];
    assert_eq!(iteration_order(&keys), want);
    // A map-sized set (1554 nodes, several resizes): the first entries and a checksum.
    let big: Vec<NodeKey> = (-2..40).flat_map(|x| (-3..34).map(move |y| (x, y))).collect();
    let o = iteration_order(&big);
    assert_eq!(&o[..12], &[1479, 1025, 1404, 950, 855, 1234, 1159, 1168, 1547, 1093, 1452, 288]);
    assert_eq!(o.iter().enumerate().map(|(i, &v)| (i * v) as u64).sum::<u64>(), 933465478);
}

#[test]
fn dijkstra_ties_follow_the_tie_order() {
    // A square: (0,0) → (1,0) and (0,1), both → (1,1); two equal routes. The tie order
    // decides which of the two middle nodes becomes (1,1)'s predecessor.
    let nodes = [(0, 0), (1, 0), (0, 1), (1, 1)];
    let adj: HashMap<NodeKey, Vec<NodeKey>> = [
        ((0, 0), vec![(1, 0), (0, 1)]),
        ((1, 0), vec![(0, 0), (1, 1)]),
        ((0, 1), vec![(0, 0), (1, 1)]),
        ((1, 1), vec![(1, 0), (0, 1)]),
    ]
    .into_iter()
    .collect();
    let nb = |k: NodeKey| adj.get(&k).map(|v| v.as_slice());
    let a = dijkstra_ties(&nodes, (0, 0), TieBreak::NodeOrder, nb);
    let b = dijkstra_ties(&nodes, (0, 0), TieBreak::ReverseNodeOrder, nb);
    // The tree path to (1, 1) (without the start) goes through the tie's winner.
    assert_eq!(a.path_to((1, 1)), vec![(1, 0), (1, 1)]);
    assert_eq!(b.path_to((1, 1)), vec![(0, 1), (1, 1)]);
    let slots = python_set_slots(&nodes);
    let first = if slots[1] < slots[2] { (1, 0) } else { (0, 1) };
    assert_eq!(dijkstra_ties(&nodes, (0, 0), TieBreak::PythonSet, nb).path_to((1, 1)), vec![first, (1, 1)]);
    // Unreachable interest points: the first one in tie order is returned.
    let lone: HashMap<NodeKey, Vec<NodeKey>> = HashMap::default();
    let interest: HashSet<NodeKey> = [(1, 0), (0, 1)].into_iter().collect();
    let r =
        dijkstra_until(&nodes, (0, 0), &interest, TieBreak::ReverseNodeOrder, |k| lone.get(&k).map(|v| v.as_slice()));
    assert_eq!(r.found, Some((0, 1)));
}
