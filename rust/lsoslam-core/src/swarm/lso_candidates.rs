//! LSO's candidates between their proposal and their acceptance: a phase's batch of rows,
//! each proposed for one lion, and the king's line search of eq. (10) as moves of one
//! coordinate. Acceptance is greedy: a lion takes a candidate only when it beats its fitness.

use super::Objective;

/// Candidates of one phase, with the lion each is proposed for.
pub(super) struct Batch {
    dims: usize,
    positions: Vec<f64>,
    owners: Vec<usize>,
    values: Vec<f64>,
}

/// Appends `row` to `out`. A pose's three coordinates (the filter's swarm step) are copied as
/// a fixed-size array: a copy of unknown length is a call to `memcpy`, which for three
/// numbers costs more than the copy, and every lioness's and cub's candidate is one.
#[inline(always)]
fn extend_row(out: &mut Vec<f64>, row: &[f64]) {
    match *row {
        [x, y, heading] => out.extend_from_slice(&[x, y, heading]),
        _ => out.extend_from_slice(row),
    }
}

impl Batch {
    /// An empty batch with room for `capacity` candidates of `dims` coordinates.
    pub(super) fn with_capacity(dims: usize, capacity: usize) -> Self {
        Self {
            dims,
            positions: Vec::with_capacity(dims.saturating_mul(capacity)),
            owners: Vec::with_capacity(capacity),
            values: Vec::new(),
        }
    }

    pub(super) fn push(&mut self, owner: usize, position: &[f64]) {
        extend_row(&mut self.positions, position);
        self.owners.push(owner);
    }

    /// Evaluates the batch and keeps, per lion, the best candidate that beats it.
    pub(super) fn accept<O: Objective + ?Sized>(
        &mut self,
        objective: &mut O,
        positions: &mut [f64],
        fitness: &mut [f64],
    ) -> usize {
        let count = self.owners.len();
        if count == 0 {
            return 0;
        }
        let values = &mut self.values;
        values.clear();
        values.resize(count, f64::NEG_INFINITY);
        objective.evaluate(&self.positions, &self.owners, values);
        let d = self.dims;
        for (k, &owner) in self.owners.iter().enumerate() {
            if values[k] > fitness[owner] {
                fitness[owner] = values[k];
                positions[owner * d..(owner + 1) * d]
                    .copy_from_slice(&self.positions[k * d..(k + 1) * d]);
            }
        }
        self.positions.clear();
        self.owners.clear();
        count
    }
}

/// The king's line search of eq. (10) in [`LsoKingSet::PerDimension`]: candidates that each
/// move one coordinate of the king's position at the start of the phase.
pub(super) struct Moves {
    base: Vec<f64>,
    moves: Vec<(usize, f64)>,
    values: Vec<f64>,
}

impl Moves {
    /// No moves yet, room for `capacity`.
    pub(super) fn with_capacity(capacity: usize) -> Self {
        Self {
            base: Vec::new(),
            moves: Vec::with_capacity(capacity),
            values: Vec::new(),
        }
    }

    /// The position the following moves start from (the king's at the start of the phase).
    pub(super) fn start_from(&mut self, base: &[f64]) {
        self.base.clear();
        self.base.extend_from_slice(base);
    }

    /// A candidate: the base with coordinate `d` set to `value`; returns how many are pending.
    pub(super) fn push(&mut self, d: usize, value: f64) -> usize {
        self.moves.push((d, value));
        self.moves.len()
    }

    /// Evaluates the moves and keeps, in their order, each that beats the king (`owner`) so
    /// far: the king ends on the first of the best.
    pub(super) fn accept<O: Objective + ?Sized>(
        &mut self,
        objective: &mut O,
        owner: usize,
        positions: &mut [f64],
        fitness: &mut [f64],
    ) -> usize {
        let count = self.moves.len();
        if count == 0 {
            return 0;
        }
        let values = &mut self.values;
        values.clear();
        values.resize(count, f64::NEG_INFINITY);
        objective.evaluate_moves(owner, &self.base, &self.moves, values);
        let dims = self.base.len();
        for (&(d, value), &f) in self.moves.iter().zip(values.iter()) {
            if f > fitness[owner] {
                fitness[owner] = f;
                let row = &mut positions[owner * dims..(owner + 1) * dims];
                row.copy_from_slice(&self.base);
                row[d] = value;
            }
        }
        self.moves.clear();
        count
    }
}
