//! A per-particle spatial index of landmark slots: a uniform grid of square cells, so that
//! maximum-likelihood association looks only at landmarks near an observation instead of
//! the whole map. Shared copy-on-write with the map it indexes.

use std::collections::HashMap;

use crate::fastslam::landmark_ekf::Landmark;
use crate::Point;

/// Slots of landmarks by grid cell.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GridIndex {
    cell: f64,
    buckets: HashMap<(i64, i64), Vec<u32>>,
}

impl GridIndex {
    /// An empty index with cells of `cell` metres (> 0).
    pub fn new(cell: f64) -> Self {
        Self {
            cell,
            buckets: HashMap::new(),
        }
    }

    /// The cell size (m); 0 for an index that was never configured.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    fn key(&self, p: &Point) -> (i64, i64) {
        (
            (p.x / self.cell).floor() as i64,
            (p.y / self.cell).floor() as i64,
        )
    }

    /// Indexes `slot` at `position`.
    pub fn insert(&mut self, slot: usize, position: &Point) {
        let key = self.key(position);
        self.buckets.entry(key).or_default().push(slot as u32);
    }

    /// Moves `slot` from `from` to `to` if that changes its cell.
    pub fn moved(&mut self, slot: usize, from: &Point, to: &Point) {
        let (old, new) = (self.key(from), self.key(to));
        if old == new {
            return;
        }
        if let Some(bucket) = self.buckets.get_mut(&old) {
            bucket.retain(|&s| s as usize != slot);
            if bucket.is_empty() {
                self.buckets.remove(&old);
            }
        }
        self.buckets.entry(new).or_default().push(slot as u32);
    }

    /// Re-indexes a whole map (after deletions renumbered its slots).
    pub fn rebuild<'a>(&mut self, landmarks: impl IntoIterator<Item = &'a Landmark>) {
        self.buckets.clear();
        for (slot, lm) in landmarks.into_iter().enumerate() {
            self.insert(slot, &lm.mean);
        }
    }

    /// Every slot whose landmark lies within `radius` of `q` in the map (the landmarks are
    /// read from `map`), in increasing slot order so results do not depend on hashing.
    pub fn near<M>(&self, map: &M, q: &Point, radius: f64, out: &mut Vec<usize>)
    where
        M: std::ops::Index<usize, Output = Landmark> + ?Sized,
    {
        out.clear();
        let (lo, hi) = (
            self.key(&(q - Point::new(radius, radius))),
            self.key(&(q + Point::new(radius, radius))),
        );
        let r2 = radius * radius;
        for i in lo.0..=hi.0 {
            for j in lo.1..=hi.1 {
                if let Some(bucket) = self.buckets.get(&(i, j)) {
                    out.extend(
                        bucket
                            .iter()
                            .map(|&s| s as usize)
                            .filter(|&s| (map[s].mean - q).norm_squared() <= r2),
                    );
                }
            }
        }
        out.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix2;

    #[test]
    fn finds_exactly_the_landmarks_within_the_radius() {
        let map: Vec<Landmark> = (0..400)
            .map(|k| {
                Landmark::new(
                    Point::new((k % 20) as f64 * 1.7 - 15.0, (k / 20) as f64 * 1.3 - 12.0),
                    Matrix2::identity(),
                )
            })
            .collect();
        let mut grid = GridIndex::new(2.5);
        grid.rebuild(&map);
        let mut found = Vec::new();
        for q in [
            Point::new(0.3, -0.2),
            Point::new(-14.0, 11.0),
            Point::new(40.0, 40.0),
        ] {
            grid.near(&map, &q, 3.0, &mut found);
            let brute: Vec<usize> = (0..map.len())
                .filter(|&s| (map[s].mean - q).norm() <= 3.0)
                .collect();
            assert_eq!(found, brute);
        }
        let mut moved = map.clone();
        let from = moved[7].mean;
        moved[7].mean = Point::new(30.0, 30.0);
        grid.moved(7, &from, &moved[7].mean);
        grid.near(&moved, &Point::new(30.0, 30.0), 0.5, &mut found);
        assert_eq!(found, vec![7]);
    }
}
