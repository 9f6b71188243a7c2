# The paper's population at the cheapest level, `rd-direct`, seen by many receivers: each
# sequence draws its own front end (issue 31, item 1). rd-direct makes no IF samples, so it
# models the front end in the map (docs: "Front ends drawn per sequence"): leakage and the
# DC offset as the static tones they are (the same values `frame` gives), the ADC's error as
# white noise of its power, which holds only where the thermal noise dithers the quantiser
# (a step of at most 2 sigma: the load refuses any draw outside that) and nothing clips;
# phase noise needs `frame`. A floor that fills the map therefore comes from the noise
# figure here: 8 dB puts it at -145 dBm, 40 dB at about -113 dBm (the compare report's window
# is [-130, -70] dBm), spanning the floors scenes/front_ends_dataset.yaml's coarse ADCs make
# at `frame`. Floors against `frame` with the same front ends: benchmarks/front_end_floor.py.
#
# Why these ranges: the noise figure as in front_ends_dataset.yaml, stretched to 40 dB (the
# plausibility limit a radar config warns past) to reach the floors of its coarse ADCs;
# 12- and 14-bit ADCs whose full scale (-45 to -33 dBm) keeps the thermal noise above half a
# step at the lowest noise figure, as a receiver's IF gain is set; leakage up to -50 dBm, which such an ADC takes without clipping (a radar's IF
# high-pass keeps stronger leakage out of its ADC).
radar: {preset: tef810x-paper, position_m: [0, 0, 1], antenna_pattern: gaussian, azimuth_beamwidth_deg: 120.0,
        elevation_beamwidth_deg: 30.0}
frames: 5
n_sequences: 1000
seed: 2037
fidelity: rd-direct
objects: {min: 0, max: 2}
class_mix: {pedestrian: 0.5, cyclist: 0.5}
start_range_m: {uniform: [2.0, 11.5]}
azimuth_deg: {uniform: [-20.0, 20.0]}
heading: {towards: 0.5, spread_deg: 10.0}
pedestrian:
  height_m: {normal: [1.72, 0.09], clip: [1.5, 2.0]}
  speed_mps: {uniform: [0.8, 1.8]}
  arms_still: 0.1
cyclist:
  speed_mps: {uniform: [2.0, 6.0]}
  rider_height_m: {normal: [1.75, 0.08], clip: [1.55, 2.0]}
  wheel_radius_m: 0.34
  n_spokes: 32
  gear_ratio: {uniform: [1.8, 3.2]}
  coasting: 0.2
noise: {thermal: true}
front_end:
  noise_figure_db: {uniform: [8.0, 40.0]}
  azimuth_beamwidth_deg: {uniform: [60.0, 150.0]}
  elevation_beamwidth_deg: {uniform: [20.0, 60.0]}
  adc: {probability: 0.9, bits: {choice: [12, 14]}, full_scale_dbm: {uniform: [-45.0, -33.0]}}
  leakage: {probability: 1.0, power_dbm: {uniform: [-70.0, -50.0]}, range_m: {uniform: [0.0, 0.15]}}
  dc_offset: {probability: 0.5, level_dbm: {uniform: [-95.0, -60.0]}}
