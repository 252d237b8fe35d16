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
  noise_m_s2_per_rthz: 4.6254723004563345e-05
  clip_m_s2: 0.0
  lsb_m_s2: 0.0
modes:
- f_hz: 280.13589751128484
  zeta: 0.2542883417402828
  participation_m_s2_per_n: -0.03076307813975096
- f_hz: 348.28190716071157
  zeta: 0.1929907204858399
  participation_m_s2_per_n: 0.028998001703622902
- f_hz: 1239.715672102646
  zeta: 0.05544916044995998
  participation_m_s2_per_n: 0.0011886035253158044
- f_hz: 1606.1435036429866
  zeta: 0.028969869757188328
  participation_m_s2_per_n: 0.0004813763548575663
- f_hz: 1839.355889428171
  zeta: 0.06793220006847442
  participation_m_s2_per_n: -0.002925183535100226
- f_hz: 4156.881931781432
  zeta: 0.19069765363923516
  participation_m_s2_per_n: -0.0029609599504855154
- f_hz: 4214.505024526967
  zeta: 0.0062643684335598445
  participation_m_s2_per_n: 5.1150665158318903e-05
- f_hz: 4645.728964274237
  zeta: 0.03895146258549795
  participation_m_s2_per_n: -0.0012025487381296092
- f_hz: 4792.591226233524
  zeta: 0.013151243949814628
  participation_m_s2_per_n: -0.0002059406004445512
fitted_on:
  band_hz:
  - 100.0
  - 5000.0
  bearing: '6205'
  channel: y
  clearance_um: 10.0
  fit_rms_db: 1.853
  fitted: modes (f, zeta, participation times the prior surface), sensor noise floor,
    tones
  fs_hz: 51200.0
  load_n: 50.0
  record: SB_Normal_900.npy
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
- 'mode at 280 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.14, 0.19, 1)'
- 'mode at 348 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.078, 0.34, 1.1)'
- 'mode at 4215 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.019, 7.6, 4.3)'
