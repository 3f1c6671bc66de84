//! Initial linking (paper §4): every pair of input polygons that can see
//! each other, classified fully or partially visible.
