# One cyclist riding towards the radar at 15 km/h: wheel tops at 2 v = 8.3 m/s
# alias past v_max = 6.67 m/s, as in the paper's recordings.
radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
frames: 20
seed: 13
targets:
  - type: cyclist
    position_m: [11.5, 0.8, 0.0]
    heading_deg: 180
    speed_mps: 4.17
    wheel_radius_m: 0.34
    n_spokes: 32
    gear_ratio: 2.6
noise: {thermal: true}
