# The model's beliefs fitted by proxexp calibrate to 2 run folders, named
# at the end with the fit's errors; use with dynamics=opposed_box_fitted (decision 0025).
defaults:
- dynamics_schema
- _self_
name: opposed_box_fitted
substep_s: 0.025
contact_tolerance_mm: 0.5
palm_friction: 0.7364885350440951
tip_friction: 0.0
tip_stick: false
contact: joint
support_friction: 0.36112291550082376
contact_stiffness_n_per_m: 2178.2605220273554
joint_damping_nms_per_rad: 0.04385369195562013
fingertip_friction: 0.8760422355595947
# Fitted (proxexp calibrate RUNS --set contact=joint, held out: the same command's seeds
# 0-29, first_trial=0,15) to:
#   the fiducial trials of seeds 100-129 on hand=opposed, as logged by
#   proxexp run -m object=box modality=fiducial dynamics.contact=sequential first_trial=100,115 trials=15
# 30 fitting trials, 791 model evaluations, 30 held-out trials
# fitting runs, no motion: one step mean 0.64 median 0.04 mm, ten steps mean 4.96 median 0.47 mm
# fitting runs, before: one step mean 0.53 median 0.29 mm, ten steps mean 2.11 median 1.13 mm
# fitting runs, after: one step mean 0.36 median 0.12 mm, ten steps mean 1.63 median 0.50 mm
# held-out runs, no motion: one step mean 0.70 median 0.04 mm, ten steps mean 5.27 median 0.58 mm
# held-out runs, before: one step mean 0.50 median 0.27 mm, ten steps mean 2.39 median 1.13 mm
# held-out runs, after: one step mean 0.34 median 0.10 mm, ten steps mean 1.59 median 0.43 mm
# fitted: support_friction=0.3611, palm_friction=0.7365, fingertip_friction=0.876, contact_stiffness_n_per_m=2178, joint_damping_nms_per_rad=0.04385
