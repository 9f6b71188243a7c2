# The paper's situation (de Oliveira & Bekooij 2020, Fig. 2): one pedestrian walking
# towards the fixed TEF810X radar. heading_deg 180 = towards the radar along boresight.
radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
frames: 20
seed: 11
targets:
  - type: pedestrian
    position_m: [10.5, 0.4, 0.0]     # ground point at the start
    heading_deg: 180
    speed_mps: 1.4
    height_m: 1.75
    gait_phase: 0.0
    arms: swing
noise: {thermal: true}
