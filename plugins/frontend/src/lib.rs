//! `radar-ogm-frontend` (under construction).
