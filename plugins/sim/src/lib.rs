//! `radar-ogm-sim` (under construction).
