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
  noise_m_s2_per_rthz: 4.71016706911208e-07
  clip_m_s2: 0.0
  lsb_m_s2: 0.0
modes:
- f_hz: 213.46933406159127
  zeta: 0.047294187349086164
  participation_m_s2_per_n: -5.933581323911437e-06
- f_hz: 1229.589999528032
  zeta: 0.04705385822606222
  participation_m_s2_per_n: -4.6332831674889496e-06
- f_hz: 1403.0482228643434
  zeta: 0.04883240269871001
  participation_m_s2_per_n: 1.3186190110181547e-06
- f_hz: 1920.1005090137585
  zeta: 0.04400976123733344
  participation_m_s2_per_n: 1.8928350056914397e-05
- f_hz: 2053.243274696475
  zeta: 0.04960701360634417
  participation_m_s2_per_n: -5.2947520528169385e-06
- f_hz: 2592.4963958113376
  zeta: 0.046458583964145976
  participation_m_s2_per_n: -1.9868903313153548e-06
- f_hz: 2798.0718045829913
  zeta: 0.04641559738830274
  participation_m_s2_per_n: -1.6443694262669074e-06
- f_hz: 4295.310015716462
  zeta: 0.054312075661096165
  participation_m_s2_per_n: 4.610458447350575e-06
- f_hz: 4818.044387759428
  zeta: 0.052299456423090133
  participation_m_s2_per_n: -1.481878520569607e-05
tones:
- f_hz: 599.772
  amp_m_s2: 1.4017076219618812e-05
  width_hz: 0.0
fitted_on:
  band_hz:
  - 100.0
  - 5000.0
  bearing: '6205'
  channel: y
  clearance_um: 10.0
  fit_rms_db: 2.054
  fitted: modes (f, zeta, participation times the prior surface), sensor noise floor,
    tones
  fs_hz: 51200.0
  load_n: 50.0
  record: SQ_Normal_900.npy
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
- 'mode at 213 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 1.6, 9.7, 0.48)'
- 'mode at 1403 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.044, 1.9, 2.1)'
- 'mode at 2053 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.04, 1, 2.1)'
- 'mode at 2592 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.029, 1.9, 2.7)'
- 'mode at 2798 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.036, 2.2, 2.5)'
