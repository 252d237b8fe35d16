# bearing-ros bench-transfer: the two HIT-SM rigs (config/rigs/hit_sm_sq.yaml and hit_sm_sb.yaml,
# fitted by bearing-ros fit-rig on SQ_Normal_900 and SB_Normal_900 alone), one drawn per record,
# with their parameters drawn around the fits (domain randomisation), the 6205, HIT-SM's speeds
# (600-1200 rpm) and its seeded defects (2-8 degrees of raceway: 0.5-3.3 mm). Each rig was
# fitted at a working rate of 12.8 kHz, so it is simulated there. docs/datasets.md, "Sim-to-real".
name: hit-sm-rigs-randomised
records: 400
duration_s: 1.0
fs_hz: 12800
seed: 23
bearing: "6205"
conditions: [normal, outer, inner, ball]
indicators: false
shard_records: 16
rig: {choice: [hit_sm_sq, hit_sm_sb]}
rpm: [550, 1300]
load_n: [30, 1000]
clearance_um: [0, 30]
defect_width_mm: [0.4, 3.5]
cage_slip: [0.0, 0.02]
sensor_gain: [0.8, 1.25]
mode_freq_scale: [0.8, 1.25]
mode_zeta_scale: [0.5, 2.0]
mode_gain_scale: [0.3, 3.0]
surface_scale: [0.3, 3.0]
tone_scale: [0.0, 2.0]
daq_noise_scale: [0.3, 3.0]
spacing_scale: [0.5, 2.5]     # the rig's ball spacing (prior 0.4 deg RMS: 1 % of the ball pass) 0.2-1 deg
