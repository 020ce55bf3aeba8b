//! The planning core: Conflict-Based Search on weighted grids.
