# yaml-language-server: $schema=schema/opensim.schema.json
# Every key, its type and meaning: docs/parameters.md (from params/schema/opensim.schema.json).
# OpenSim scaling and inverse-kinematics settings (analysis/opensim/, paper section 3.3).
# Units: Hz, seconds, metres for OpenSim tolerances; weights are dimensionless.

filter:
  # Paper 3.3: "30 Hz, 6th order Butterworth". The one marker low-pass of the compendium
  # (analysis.core.kinematics.filtering, also the ingest's): a 3rd-order Butterworth run forward and
  # backward (scipy.signal.sosfiltfilt), zero phase, effective 6th-order roll-off
  # (-36 dB/octave), -3 dB at 30 Hz (Winter's double-pass cut-off correction).
  cutoff_hz: 30.0
  design_order: 3        # order of the single-pass design; effective order = 2 * design_order
  correct_cutoff: true   # -3 dB at cutoff_hz (false: -6 dB)
  bridge_gaps: false     # each valid run filtered on its own (OpenSim ignores missing markers)

ik:
  # OpenSim IK solver convergence tolerance (OpenSim default 1e-5). At 1e-5 the solution
  # stops where the last digits of the arithmetic steer it: another BLAS kernel
  # (OPENBLAS_CORETYPE=Sandybridge vs Haswell) moved joint angles by up to 0.17 deg and the
  # knee by 0.05 deg (Y4 trial 12); at 1e-9 by 1.7e-5 and 2e-6 deg, below what is published.
  accuracy: 1.0e-9
  constraint_weight: .inf  # the project model has no kinematic constraints; inf = strict
  # Anatomical markers only (not the IMU triads RTH1..3/RSH1..3, as in the paper).
  # Bony landmarks weigh more than skin-surface markers on soft tissue (RTHI, RTIB).
  marker_weights:
    RASI: 10
    LASI: 10
    RPSI: 10
    LPSI: 10
    RTHI: 1
    LTHI: 1
    RKNE: 10
    LKNE: 10
    RKNM: 10
    LKNM: 10
    RTIB: 1
    LTIB: 1
    RANK: 10
    LANK: 10
    RANM: 10
    LANM: 10
    RHEE: 5
    LHEE: 5
    RTOE: 5
    LTOE: 5

scale:
  # ModelScaler: measurement-based factors, each = mean over its marker pairs of
  # (distance in the static trial) / (distance in the generic model), applied to the
  # listed body axes. Every marker pair is in the same body or across one joint at the
  # default (upright) pose, as in gait2392's scale setup.
  measurements:
    pelvis_width:
      pairs: [[RASI, LASI]]
      bodies: {pelvis: "Z"}
    pelvis_depth:
      pairs: [[RASI, RPSI], [LASI, LPSI]]
      bodies: {pelvis: "X Y"}
    thigh_r:
      pairs: [[RASI, RKNE]]
      bodies: {femur_r: "X Y Z"}
    thigh_l:
      pairs: [[LASI, LKNE]]
      bodies: {femur_l: "X Y Z"}
    shank_r:
      pairs: [[RKNE, RANK], [RKNM, RANM]]
      bodies: {tibia_r: "X Y Z"}
    shank_l:
      pairs: [[LKNE, LANK], [LKNM, LANM]]
      bodies: {tibia_l: "X Y Z"}
    foot_r:
      pairs: [[RHEE, RTOE]]
      bodies: {calcn_r: "X Y Z"}
    foot_l:
      pairs: [[LHEE, LTOE]]
      bodies: {calcn_l: "X Y Z"}
  preserve_mass_distribution: true
  default_mass_kg: 75.0
  # a required marker missing in more than this fraction of static frames is an error
  max_static_missing_fraction: 0.5
  # MarkerPlacer: IK on the static pose, then move the model markers onto the data.
  # Weights as for IK. Optional coordinate tasks (value in degrees) pin coordinates of the
  # static pose; empty = the knee datum comes from the markers alone (as with gait2392).
  marker_placer_coordinate_tasks: {}
