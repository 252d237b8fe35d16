# bearing-ros bench-transfer: the CWRU drive-end rig (config/rigs/cwru_drive_end.yaml, fitted by
# bearing-ros fit-rig on CWRU record 97) with its parameters drawn around the fit (domain
# randomisation), CWRU's bearing (6205) and the speeds of the shared data's records (CWRU
# 1720-1797 rpm, HIT-SM 600-1200 rpm). docs/datasets.md, "Sim-to-real".
name: cwru-rig-randomised
records: 400
duration_s: 1.0
fs_hz: 12000
seed: 23
bearing: "6205"
conditions: [normal, outer, inner, ball]
indicators: false
shard_records: 16
rig: cwru_drive_end
rpm: [600, 1800]
load_n: [200, 2000]
clearance_um: [0, 30]
defect_width_mm: [0.15, 1.0]
defect_profile: {choice: [step, geometric]}   # CWRU 0.715 -> 0.772 (seed 23), 0.759 -> 0.825 (24)
cage_slip: [0.0, 0.02]
sensor_gain: [0.8, 1.25]
mode_freq_scale: [0.8, 1.25]
mode_zeta_scale: [0.5, 2.0]
mode_gain_scale: [0.3, 3.0]
surface_scale: [0.3, 3.0]
tone_scale: [0.0, 2.0]
daq_noise_scale: [0.3, 3.0]
spacing_scale: [0.5, 2.5]     # the rig's ball spacing (prior 0.4 deg RMS: 1 % of the ball pass) 0.2-1 deg
