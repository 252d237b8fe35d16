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
  noise_m_s2_per_rthz: 0.0019098134189401415
  clip_m_s2: 0.0
  lsb_m_s2: 0.0
modes:
- f_hz: 146.25296263768112
  zeta: 0.1571236903904518
  participation_m_s2_per_n: 0.3981126518007548
- f_hz: 391.43559303579184
  zeta: 0.03368156127240042
  participation_m_s2_per_n: 0.35503210558877185
- f_hz: 585.6017984816259
  zeta: 0.05729115427179293
  participation_m_s2_per_n: -0.6278489599823522
- f_hz: 2544.29339278455
  zeta: 0.06138762440323925
  participation_m_s2_per_n: 0.07484861152995026
- f_hz: 2563.1301968844477
  zeta: 0.026020348987868126
  participation_m_s2_per_n: -0.027379883168803555
- f_hz: 2888.067573596081
  zeta: 0.025833840037352986
  participation_m_s2_per_n: -0.0155312460849221
- f_hz: 3311.53607878596
  zeta: 0.0426960781004069
  participation_m_s2_per_n: -0.02853707216047902
- f_hz: 4121.531529493124
  zeta: 0.12120502116152691
  participation_m_s2_per_n: -0.3336022653087469
- f_hz: 4128.142080832106
  zeta: 0.06389594415135007
  participation_m_s2_per_n: 0.2429622514607044
tones:
- f_hz: 1436.745
  amp_m_s2: 0.15160579350718187
  width_hz: 0.0
- f_hz: 4144.434
  amp_m_s2: 0.5895500103943846
  width_hz: 0.0
- f_hz: 4264.186
  amp_m_s2: 0.408625988330832
  width_hz: 0.0
fitted_on:
  band_hz:
  - 100.0
  - 5000.0
  bearing: '6205'
  channel: y
  clearance_um: 10.0
  fit_rms_db: 2.584
  fitted: modes (f, zeta, participation times the prior surface), sensor noise floor,
    tones
  fs_hz: 48000.0
  load_n: 400.0
  record: cwru_97_Normal_0_DE.npy
  rpm: 1797.0
  work_fs_hz: 12000.0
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
- 'mode at 2544 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.018, 0.75, 1.4)'
- 'mode at 2563 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.0072, 1.6, 3.9)'
- 'mode at 4122 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.012, 1.6, 4.6)'
- 'mode at 4128 Hz: kept for the spectrum''s shape, not identified (sd of log f, zeta,
  |r|: 0.028, 2.1, 6.4)'
