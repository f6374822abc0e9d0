"""Datasets: seeded generation, the sample and split file schema, stratified and domain splits; the URDF."""
