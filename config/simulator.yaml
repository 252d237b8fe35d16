# Parameters of the simulator node (`--ros-args --params-file config/simulator.yaml`).
# These are the node's defaults (model.Operating, the integrator's and make_model's defaults,
# nodes/simulator.py STREAM_DEFAULTS); test/test_ros_config.py keeps them equal. A range in a
# comment is the one the node checks, bearing_ros/limits.py's (its one home: change it there,
# then here); test/test_config_ranges.py fails when one differs or a checked parameter has none.
# A whole number is taken for a double (rpm: 1000 is 1000.0), and a number for a string
# (bearing: 6205 is "6205").
/**:
  ros__parameters:
    rpm: 1500.0              # shaft speed, rev/min [0, 20000]
    load_n: 1600.0           # radial load, N (0, 1e5]
    clearance_um: 20.0       # diametral radial internal clearance, um [0, 500]
    condition: normal        # normal | outer | inner | ball
    defect_profile: step     # step | geometric
    rpm_ramp_s: 0.0          # time a newly set rpm takes to reach (linear ramp), s [0, 3600]
    defect_width_mm: 0.8     # spall width, mm [0, 5]
    defect_depth_mm: 0.1     # spall depth, mm [0, 1]
    defect_angle_deg: 0.0    # race spall from the load-zone centre, deg (90: 3:00, 180: 12:00) [-180, 180]
    bearing: "6206"          # designation in config/bearings.yaml
    bearing_file: ""         # YAML geometry (flat or keyed by name); "": the catalogue
    fs_hz: 25600.0           # output sample rate, Hz [1000, 204800]
    chunk_s: 0.1             # chunk duration, s [0.001, 1]
    noise_rms: 0.0           # white sensor noise, RMS m/s^2 [0, 1e4]
    cage_slip: 0.0           # random cage slip per ball pass, fraction [0, 0.2]
    defect_growth_mm_per_h: 0.0  # spall width growth per hour of running, mm/h [0, 1000]
    seed: -1                 # noise/slip seed; -1: fresh entropy [-1, 2147483647]
    realtime: true           # pace by the sample clock
    structure_file: ""       # YAML rig (Structure fields, sensor_gain); "": the paper's rig
    sensor_gain: 1.0         # output gain, times the structure file's (0, 100]; live
