//! The human-vision effects of Ward Larson, Rushmeier & Piatko 1997 §5 and
//! pcond: veiling glare, scotopic colour loss and loss of acuity, applied per
//! pixel in pcond's order: acuity blur → add veil → colour loss → tone map.

pub mod acuity;
pub mod cells;
pub mod glare;
pub mod scotopic;
