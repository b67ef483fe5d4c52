"""radar_ogm_train: PyTorch training of the radar-ogm learned estimators (thesis ch. 3),
exported to ONNX under the DESIGN.md §5 contract."""

__version__ = "0.1.0"
