# One pedestrian walking away from the radar (heading 0 = along boresight, receding).
radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
frames: 20
seed: 12
targets:
  - type: pedestrian
    position_m: [2.5, -0.3, 0.0]
    heading_deg: 0
    speed_mps: 1.2
    height_m: 1.68
    gait_phase: 0.3
noise: {thermal: true}
