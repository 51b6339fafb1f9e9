//! Measurement chains end to end on the virtual rig's images (stripes, the
//! laser cross, dot-grid screens, the seed's stereo experiments): one module
//! per chain, in one test binary so the crate is linked once.

mod lasercross_chain;
mod lasercross_dot_grid;
mod lasercross_lens;
mod seed_experiments;
mod stripe_edges;
mod stripe_rig_sweep;
