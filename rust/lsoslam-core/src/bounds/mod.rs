//! Lower bounds on what any estimator can achieve on a run: the posterior Cramér-Rao bound
//! of the pose.

pub mod pcrb;

pub use pcrb::{pcrb, pcrb_interruptible, TrueRun};
