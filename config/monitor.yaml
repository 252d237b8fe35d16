# Parameters of the monitor node (`--ros-args --params-file config/monitor.yaml`).
# These are the node's defaults (the simulator's for the stream, stream_facts.MonitorSettings
# for the rest); test/test_ros_config.py keeps them equal. A range in a comment is the one the
# node checks, bearing_ros/limits.py's (its one home: change it there, then here);
# test/test_config_ranges.py fails when one differs or a checked parameter has none. fs_hz ...
# defect_depth_mm only hold until stream metadata arrives, or always with use_stream_meta: false
# (a real sensor).
/**:
  ros__parameters:
    use_stream_meta: true    # take fs, bearing, speed, load, noise and spall size from vibration/meta
    fs_hz: 25600.0           # sample rate, Hz [1000, 1e6]
    bearing: "6206"          # designation in config/bearings.yaml
    bearing_file: ""         # YAML geometry (flat or keyed by name); "": the catalogue
    rpm: 1500.0              # shaft speed, rev/min [0, 20000]
    load_n: 1600.0           # radial load, N (0, 1e5]
    noise_rms: 0.0           # sensor noise, RMS m/s^2 (enters the calibration) [0, 1e4]
    defect_width_mm: 0.8     # spall width the fault curves assume, mm [0, 5]
    defect_depth_mm: 0.1     # spall depth the fault curves assume, mm (capped by the ball) [0, 1]
    channel: "y"             # analysed axis: x or y (load direction)
    window_s: 1.0            # analysis window, s [0.1, 60]
    hop_s: 0.25              # time between updates, s (window = whole number of hops) [0.01, 60]
    max_chunk_s: 4.0         # longest chunk analysed, s of data [0.01, 600]; longer: refused
    hysteresis_updates: 5    # windows in a row to move a level the interval leaves open [1, 1000]
    hardware_id: ""          # status hardware_id; "": the bearing's designation
    structure_file: ""       # YAML rig assumed (Structure fields, sensor_gain); "": the paper's
    baseline: ""             # set live: next window is the baseline at this clearance (um, or ISO class e.g. CN); "": none
    baseline_file: ""        # JSON file keeping the baseline across restarts; "": not kept
    surface_file: ""         # calibration surface (bearing-ros calibrate); "": none, banks on demand
    calibration_cache: ""    # bank cache dir; "": $BEARING_ROS_CACHE or ~/.cache/bearing_ros; "memory": none
