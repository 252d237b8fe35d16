# bearing-ros bench-transfer: the same records as cwru_randomised.yaml (bearing, speeds, loads,
# clearances, spall widths, conditions, seed) on the paper's rig (config/rigs/paper.yaml) with
# no randomisation of the rig: what the rig's realism adds. docs/datasets.md, "Sim-to-real".
name: cwru-paper-rig
records: 400
duration_s: 1.0
fs_hz: 12000
seed: 23
bearing: "6205"
conditions: [normal, outer, inner, ball]
indicators: false
shard_records: 16
rig: paper
rpm: [600, 1800]
load_n: [200, 2000]
clearance_um: [0, 30]
defect_width_mm: [0.15, 1.0]
