# Randomised dataset mimicking the paper's recordings (de Oliveira & Bekooij 2020,
# section II): NXP TEF810X at 77 GHz, 20 frames/s, 128 x 128 maps to 12.8 m and
# +-24 km/h; at most two objects at a time, pedestrians or cyclists, each going
# towards or away from a fixed radar. Sequences of 5 frames, as the
# Generator-Predictor uses (one generated frame plus four predicted).
radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
frames: 5
n_sequences: 500
seed: 2020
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
  speed_mps: {uniform: [2.0, 6.0]}          # the paper's v_max is 6.67 m/s
  rider_height_m: {normal: [1.75, 0.08], clip: [1.55, 2.0]}
  wheel_radius_m: 0.34
  n_spokes: 32
  gear_ratio: {uniform: [1.8, 3.2]}
  coasting: 0.2
noise: {thermal: true}
