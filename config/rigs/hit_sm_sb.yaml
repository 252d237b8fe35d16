# bearing-ros fit-rig: a rig fitted on one healthy record; read not_identified
shaft_mass_kg: 1.32
housing_mass_kg: 0.46
sensor_mass_kg: 0.02
housing_stiffness_n_per_m: 1200000000.0
sensor_stiffness_n_per_m: 40000000.0
housing_damping_ns_per_m: 939.62
sensor_damping_ns_per_m: 17.89
contact_damping_ratio: 0.1
youngs_pa: 208000000000.0
poisson: 0.3
paper_housing: false
sensor_gain: 1.0
surface:
  waviness_um: 0.1
  roughness_um: 0.03
  waves_split: 20
  waves_max: 1000
  seed: 1
  spacing_deg: 0.4
daq:
  noise_m_s2_per_rthz: 4.292859237802479e-05
  clip_m_s2: 0.0
  lsb_m_s2: 0.0
modes:
- f_hz: 253.00463917056786
  zeta: 0.26770101380656147
  participation_m_s2_per_n: -0.020531551124972732
- f_hz: 342.3567591206212
  zeta: 0.15123669711242435
  participation_m_s2_per_n: 0.019633693803652565
- f_hz: 1286.3312113072468
  zeta: 0.08329596532836306
  participation_m_s2_per_n: 0.0014991308926391173
- f_hz: 1683.4909578949796
  zeta: 0.06446774401398896
  participation_m_s2_per_n: 0.0015093610701489323
- f_hz: 1935.5131069869785
  zeta: 0.022730405001230924
  participation_m_s2_per_n: -0.0005628215189818192
- f_hz: 2229.723690159092
  zeta: 0.17585857942784044
  participation_m_s2_per_n: -0.0021447463265727514
- f_hz: 4136.219634340391
  zeta: 0.09662927528116895
  participation_m_s2_per_n: 0.0013202780538357477
- f_hz: 4702.510027605621
  zeta: 0.022149136137079414
  participation_m_s2_per_n: -0.0005964453901218075
- f_hz: 4816.753742814917
  zeta: 0.03248760182003701
  participation_m_s2_per_n: -0.0011078155762525316
fitted_on:
  band_hz:
  - 100.0
  - 5000.0
  bearing: '6205'
  channel: y
  clearance_um: 10.0
  fit_rms_db: 1.617
  fitted: modes (f, zeta, participation times the prior surface), sensor noise floor,
    tones
  fs_hz: 51200.0
  load_n: 50.0
  record: SB_Normal_900.npy
  rpm: 900.0
  work_fs_hz: 12800.0
not_identified:
- 'surface: the prior (waviness 0.1 um, roughness 0.03 um, ball spacing 0.4 deg RMS);
  a healthy record fixes only its product with the participations, so a fault''s impact
  level is not predicted'
- 'sensor_gain: 1, the record''s unit (degenerate with the participations)'
- 'machine: off (a broadband machine force is not separable from the bearing''s own
  background in a healthy record)'
- 'shaft_forces: off (the 1x/2x lines pass the low modes, whose participations are
  fixed only relative to each other)'
- 'jitter: off (a healthy record has no impacts to time)'
- 'daq.clip_m_s2: 0 (a clipped record is refused, so its range is not seen)'
