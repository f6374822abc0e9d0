"""The patient and the image: a CT on the table top, its body outline as collision shapes, the X-ray geometry
of each configuration and its digitally reconstructed radiograph (DiffDRR)."""
