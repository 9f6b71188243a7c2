# One cyclist riding away from the radar at 11 km/h.
radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
frames: 20
seed: 14
targets:
  - type: cyclist
    position_m: [2.5, -0.6, 0.0]
    heading_deg: 0
    speed_mps: 3.0
    n_spokes: 32
    gear_ratio: 2.2
noise: {thermal: true}
