//! A static bounding-volume hierarchy over axis-aligned boxes: the broad phase of the static
//! world. Built once by median splits on the longest axis; queried with a box and a visitor
//! that can stop the traversal early (the first collision found ends a validity check).

use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};

#[derive(Clone, Debug)]
struct Node {
    aabb: Aabb,
    /// Leaf: items[start..start+count]; inner: children at `start` and `start + 1`.
    start: u32,
    count: u32,
}

#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    items: Vec<u32>,
    boxes: Vec<Aabb>,
}

const LEAF_SIZE: usize = 2;

impl Bvh {
    pub fn build(boxes: &[Aabb]) -> Self {
        let mut bvh = Bvh { nodes: Vec::new(), items: (0..boxes.len() as u32).collect(), boxes: boxes.to_vec() };
        if boxes.is_empty() {
            return bvh;
        }
        bvh.nodes.push(Node { aabb: Aabb::new_invalid(), start: 0, count: 0 });
        let n = bvh.items.len();
        bvh.build_node(0, 0, n, boxes);
        bvh
    }

    fn build_node(&mut self, node: usize, lo: usize, hi: usize, boxes: &[Aabb]) {
        let mut aabb = boxes[self.items[lo] as usize];
        for &i in &self.items[lo + 1..hi] {
            aabb.merge(&boxes[i as usize]);
        }
        self.nodes[node].aabb = aabb;
        if hi - lo <= LEAF_SIZE {
            self.nodes[node].start = lo as u32;
            self.nodes[node].count = (hi - lo) as u32;
            return;
        }
        let mut centres = Aabb::new_invalid();
        for &i in &self.items[lo..hi] {
            centres.take_point(boxes[i as usize].center());
        }
        let ext = centres.extents();
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mid = (lo + hi) / 2;
        self.items[lo..hi].select_nth_unstable_by(mid - lo, |&a, &b| boxes[a as usize].center()[axis].total_cmp(&boxes[b as usize].center()[axis]));
        let left = self.nodes.len();
        self.nodes.push(Node { aabb: Aabb::new_invalid(), start: 0, count: 0 });
        self.nodes.push(Node { aabb: Aabb::new_invalid(), start: 0, count: 0 });
        self.nodes[node].start = left as u32;
        self.nodes[node].count = 0;
        self.build_node(left, lo, mid, boxes);
        self.build_node(left + 1, mid, hi, boxes);
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    pub fn bounds(&self) -> Option<Aabb> {
        self.nodes.first().map(|n| n.aabb)
    }

    /// Visit every item whose box overlaps `query`; stop as soon as `visit` returns true.
    /// Returns whether the traversal was stopped.
    #[inline]
    pub fn any(&self, query: &Aabb, mut visit: impl FnMut(usize) -> bool) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            if !node.aabb.intersects(query) {
                continue;
            }
            if node.count > 0 {
                for &i in &self.items[node.start as usize..(node.start + node.count) as usize] {
                    if self.boxes[i as usize].intersects(query) && visit(i as usize) {
                        return true;
                    }
                }
            } else {
                stack[top] = node.start;
                stack[top + 1] = node.start + 1;
                top += 2;
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn finds_exactly_the_overlapping_boxes() {
        let boxes: Vec<Aabb> = (0..100)
            .map(|i| {
                let x = (i % 10) as f64 * 2.0;
                let y = (i / 10) as f64 * 2.0;
                Aabb::new(Point3::new(x, y, 0.0), Point3::new(x + 1.0, y + 1.0, 1.0))
            })
            .collect();
        let bvh = Bvh::build(&boxes);
        let q = Aabb::new(Point3::new(3.5, 3.5, 0.5), Point3::new(6.5, 4.5, 0.6));
        let mut found = vec![];
        bvh.any(&q, |i| {
            found.push(i);
            false
        });
        found.sort();
        let expected: Vec<usize> = (0..100).filter(|&i| boxes[i].intersects(&q)).collect();
        assert_eq!(found, expected);
        assert!(!expected.is_empty());
    }
}
