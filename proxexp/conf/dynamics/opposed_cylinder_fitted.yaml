# The model's beliefs fitted by proxexp calibrate to 2 run folders, named
# at the end with the fit's errors; use with dynamics=opposed_cylinder_fitted (decision 0025).
defaults:
- dynamics_schema
- _self_
name: opposed_cylinder_fitted
substep_s: 0.025
contact_tolerance_mm: 0.5
palm_friction: 1.4747575012868186
tip_friction: 0.0
tip_stick: false
contact: joint
support_friction: 0.0852101184752444
contact_stiffness_n_per_m: 2019.9528635880579
joint_damping_nms_per_rad: 0.10479660678390891
fingertip_friction: 2.4064819101508386
# Fitted (proxexp calibrate RUNS --set contact=joint, held out: the same command's seeds
# 0-29, first_trial=0,15) to:
#   the fiducial trials of seeds 100-129 on hand=opposed, as logged by
#   proxexp run -m modality=fiducial dynamics.contact=sequential first_trial=100,115 trials=15
# 30 fitting trials, 782 model evaluations, 30 held-out trials
# fitting runs, no motion: one step mean 1.82 median 0.26 mm, ten steps mean 12.46 median 3.33 mm
# fitting runs, before: one step mean 1.56 median 0.62 mm, ten steps mean 7.64 median 2.31 mm
# fitting runs, after: one step mean 1.14 median 0.67 mm, ten steps mean 5.76 median 2.12 mm
# held-out runs, no motion: one step mean 1.82 median 0.48 mm, ten steps mean 12.60 median 4.83 mm
# held-out runs, before: one step mean 0.94 median 0.44 mm, ten steps mean 3.63 median 1.45 mm
# held-out runs, after: one step mean 0.79 median 0.45 mm, ten steps mean 2.61 median 1.83 mm
# fitted: support_friction=0.08521, palm_friction=1.475, fingertip_friction=2.406, contact_stiffness_n_per_m=2020, joint_damping_nms_per_rad=0.1048
