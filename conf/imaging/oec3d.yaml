# The X-ray system of the clinical verbs (carmkin xray, ik, plan, show) and the patient on the table top.
# docs/imaging.md: the frames, the projection matrix and where each value comes from.
# The beam is the end-effector's x axis: the source at +x, the detector at -x (the URDF's shapes).
source_x_m: 0.50          # the focal spot; carmkin: the outer face of the URDF's source housing (0.425-0.50 m)
detector_x_m: -0.425      # the detector's entrance plane; carmkin: the front face of the URDF's detector
                          #   cylinder (0.425-0.75 m). SID = 0.925 m
detector_mm: 200.0        # side of the square active area; carmkin: the diameter of the URDF's detector (r 0.1 m)
pixels: 256               # per side; 0.78 mm pixels, 0.42 mm at the isocentre (magnification 1.85)
# Linear attenuation of water at 60 keV (NIST XCOM: 0.2059 cm^2/g, 1 g/cm^3), the effective energy of a
# fluoroscopy beam of about 80 kVp; mu = mu_water (1 + HU / 1000), clipped at 0 (air).
mu_water_per_mm: 0.02059
drr:
  renderer: trilinear     # DiffDRR's renderer: trilinear (samples along each ray) | siddon (exact line integrals)
  voxel_mm: 2.0           # the CT is resampled to this spacing where it is finer: the time per image against the
                          #   agreement with Siddon on the native CT (docs/imaging.md, python -m carmkin.bench.xray)
  step_voxels: 1.0        # trilinear: the sample spacing along a ray, in voxels of the resampled CT
  batch: 8                # images rendered at once
max_ct_mib: 2048          # a CT larger than this as float32 is refused (the machine has 24 GiB; the example: 133 MiB)
patient:
  position: supine        # supine (anterior up, towards the table top's +x) | prone
  head: +z                # the table-top axis towards the patient's head: +z | -z
  lift_m: 0.0             # the body's lowest surface point above the table top (0: lying on it)
  lateral_m: 0.0          # the body's centre across the table (table-top y)
  longitudinal_m: 0.35    # the CT's centre along the table (table-top z; the isocentre at q = 0 is at 0.35)
  # Body outline: CT voxels above this (HU) are the body. carmkin: between air (-1000 HU) and fat (about
  # -100 HU); -350 HU is the usual body-contour threshold of radiotherapy planning systems.
  body_hu: -350
  surface_mm: 6.0         # the outline's grid (marching cubes, scikit-image): the surface is within this of the CT's
  slabs: 6                # convex pieces along the body for the collision check (each the hull of its slab)
