# A pedestrian walking towards the radar down a 3 m wide corridor of plasterboard
# walls: each wall bounce on the way out or back adds a ghost of the walker at the
# bounce path's length (range (d_direct + d_bounce) / 2 and d_bounce), with its own
# micro-Doppler. The far end wall returns a static line at 12 m.
radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
frames: 5
seed: 25
backend: raytrace   # what computes the paths (auto: the image method from tolerance_db 0.85, its measured error)
fidelity: auto      # the level and the re-tracing interval from the error budget (tolerance_db, 0.5 dB)
targets:
  - type: pedestrian
    position_m: [9.0, 0.2, 0.0]
    heading_deg: 180
    speed_mps: 1.3
    height_m: 1.70
environment:
  ground: {height_m: 0.0, material: floorboard}
  walls:
    - {position_m: [6.0, 1.5, 1.4], size_m: [12.0, 2.8], material: plasterboard, thickness_m: 0.1}
    - {position_m: [6.0, -1.5, 1.4], size_m: [12.0, 2.8], material: plasterboard, thickness_m: 0.1}
    - {position_m: [12.0, 0.0, 1.4], size_m: [3.0, 2.8], orientation_deg: [90, 0, 0], material: concrete}
noise: {thermal: true}
