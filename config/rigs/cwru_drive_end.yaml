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
  noise_m_s2_per_rthz: 0.0019721397600027824
  clip_m_s2: 0.0
  lsb_m_s2: 0.0
modes:
- f_hz: 127.79484312701095
  zeta: 0.19900305758518488
  participation_m_s2_per_n: 0.5083787434359421
- f_hz: 576.6415985691694
  zeta: 0.052454596702553355
  participation_m_s2_per_n: -0.42521520315393874
- f_hz: 2584.8260929330936
  zeta: 0.04498420195520033
  participation_m_s2_per_n: -0.08542059953735767
- f_hz: 2601.5449471372167
  zeta: 0.08275841756939528
  participation_m_s2_per_n: 0.25833737323483086
- f_hz: 2705.3387970814615
  zeta: 0.1257877001851062
  participation_m_s2_per_n: -0.2019005604881563
- f_hz: 3219.357871025301
  zeta: 0.012591379636922704
  participation_m_s2_per_n: 0.01604696115454935
- f_hz: 4007.9764490629427
  zeta: 0.017131016510403402
  participation_m_s2_per_n: 0.005571545793611732
- f_hz: 4213.300587869256
  zeta: 0.11844570255753066
  participation_m_s2_per_n: -0.08294265050969497
- f_hz: 4587.830460386315
  zeta: 0.0843400231515338
  participation_m_s2_per_n: 0.023619524328570212
tones:
- f_hz: 1436.497
  amp_m_s2: 0.15582593043067952
  width_hz: 0.0
- f_hz: 4024.563
  amp_m_s2: 0.11657014366345078
  width_hz: 0.0
- f_hz: 4144.434
  amp_m_s2: 0.5908019251568223
  width_hz: 0.0
- f_hz: 4190.253
  amp_m_s2: 0.10332743297068907
  width_hz: 0.0
- f_hz: 4264.186
  amp_m_s2: 0.41384581143537297
  width_hz: 0.0
- f_hz: 4383.993
  amp_m_s2: 0.19375699454816578
  width_hz: 0.0
fitted_on:
  band_hz:
  - 100.0
  - 5000.0
  bearing: '6205'
  channel: y
  clearance_um: 10.0
  fit_rms_db: 2.884
  fitted: modes (f, zeta, participation times the prior surface), sensor noise floor,
    tones
  fs_hz: 48000.0
  load_n: 400.0
  record: cwru_97_Normal_0_DE.npy
  rpm: 1797.0
  work_fs_hz: 12000.0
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
- 'mode at 2585 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.0095, 2.1, 9.6)'
- 'mode at 2602 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.079, 2.8, 3.3)'
- 'mode at 2705 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.18, 0.41, 6.6)'
- 'mode at 4008 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.041, 2.7, 3.3)'
- 'mode at 4588 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.037, 1.5, 2.2)'
