//! Flicker metrics (SCIENCE.md §6).
