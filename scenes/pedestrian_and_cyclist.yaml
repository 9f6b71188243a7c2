# Two objects at once (the paper's maximum): a pedestrian walking away and a cyclist
# coming towards the radar.
radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
frames: 20
seed: 15
targets:
  - type: pedestrian
    position_m: [3.0, 1.0, 0.0]
    heading_deg: 5
    speed_mps: 1.3
    height_m: 1.8
  - type: cyclist
    position_m: [11.0, -1.2, 0.0]
    heading_deg: 175
    speed_mps: 3.5
    n_spokes: 32
noise: {thermal: true}
