//! Integration tests of `radar-ogm-cfar`: one binary, a module per topic.

mod estimator;
mod ism;
mod oscfar;
mod scene;
