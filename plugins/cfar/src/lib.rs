//! `radar-ogm-cfar` (under construction).
