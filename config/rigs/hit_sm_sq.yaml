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
daq:
  noise_m_s2_per_rthz: 4.6688269809586687e-07
  clip_m_s2: 0.0
  lsb_m_s2: 0.0
modes:
- f_hz: 214.26088991731615
  zeta: 0.04894417097626526
  participation_m_s2_per_n: -6.512002166594995e-06
- f_hz: 1217.6321526572344
  zeta: 0.051016321066420615
  participation_m_s2_per_n: -5.123310135783875e-06
- f_hz: 1385.834094838134
  zeta: 0.049788397194271236
  participation_m_s2_per_n: 1.0333923315407913e-06
- f_hz: 1919.3102795460734
  zeta: 0.04058452216731445
  participation_m_s2_per_n: 1.9331771943067067e-05
- f_hz: 2296.108093214164
  zeta: 0.049129828313653943
  participation_m_s2_per_n: 1.2720607349440802e-06
- f_hz: 2542.3159739784505
  zeta: 0.04994700866015664
  participation_m_s2_per_n: 1.3048270227860448e-07
- f_hz: 2830.629755112237
  zeta: 0.04905933457013878
  participation_m_s2_per_n: -2.0686369283448077e-06
- f_hz: 4441.913541956782
  zeta: 0.052833893272341365
  participation_m_s2_per_n: 6.2927253363242784e-06
- f_hz: 4748.254572607632
  zeta: 0.055733822065848294
  participation_m_s2_per_n: 1.7913661868386293e-05
tones:
- f_hz: 599.772
  amp_m_s2: 1.3971879700172162e-05
  width_hz: 0.0
fitted_on:
  band_hz:
  - 100.0
  - 5000.0
  bearing: '6205'
  channel: y
  clearance_um: 10.0
  fit_rms_db: 2.164
  fitted: modes (f, zeta, participation times the prior surface), sensor noise floor,
    tones
  fs_hz: 51200.0
  load_n: 50.0
  record: SQ_Normal_900.npy
  rpm: 900.0
  work_fs_hz: 12800.0
not_identified:
- 'surface: the prior (waviness 0.1 um, roughness 0.03 um); a healthy record fixes
  only its product with the participations, so a fault''s impact level is not predicted'
- 'sensor_gain: 1, the record''s unit (degenerate with the participations)'
- 'machine: off (a broadband machine force is not separable from the bearing''s own
  background in a healthy record)'
- 'shaft_forces: off (the 1x/2x lines pass the low modes, whose participations are
  fixed only relative to each other)'
- 'jitter: off (a healthy record has no impacts to time)'
- 'daq.clip_m_s2: 0 (a clipped record is refused, so its range is not seen)'
- 'mode at 214 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 1.4, 7.7, 0.42)'
- 'mode at 1386 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.07, 2.8, 3)'
- 'mode at 2296 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.052, 2.8, 2.9)'
- 'mode at 2542 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.53, 28, 32)'
- 'mode at 2831 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.041, 1.7, 1.8)'
