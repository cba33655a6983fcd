//! Data association: which mapped landmark (if any) each observation belongs to.
//!
//! With known association the observation carries the landmark id, and every particle maps
//! the same ids in the same order, so one table (id -> slot in each particle's map) serves
//! all particles. Unknown association (per particle, maximum likelihood) replaces this table
//! with a per-particle decision and plugs in at the same point of the update.

use std::collections::HashMap;

use crate::Measurement;

/// Observations split into those of mapped landmarks (with their slot) and new ones.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Associated {
    /// `(measurement, slot)` of already mapped landmarks, in observation order.
    pub known: Vec<(Measurement, usize)>,
    /// Measurements of landmarks seen for the first time, in observation order; they take
    /// the next free slots.
    pub new: Vec<Measurement>,
}

/// The id -> slot table of known data association.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct KnownAssociation {
    slot_of: HashMap<u64, usize>,
    ids: Vec<u64>,
}

impl KnownAssociation {
    /// Splits `observations` into mapped and new landmarks, registering the new ids.
    /// Ids must be unique within one call (checked by the caller's validation).
    pub fn associate(&mut self, observations: &[(Measurement, u64)]) -> Associated {
        let mut out = Associated::default();
        for &(z, id) in observations {
            match self.slot_of.get(&id) {
                Some(&slot) => out.known.push((z, slot)),
                None => {
                    self.slot_of.insert(id, self.ids.len());
                    self.ids.push(id);
                    out.new.push(z);
                }
            }
        }
        out
    }

    /// The landmark id of each slot.
    pub fn ids(&self) -> &[u64] {
        &self.ids
    }
}
