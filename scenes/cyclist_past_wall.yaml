# A cyclist riding towards the radar beside a concrete wall (2 m to its left):
# the wall returns a static line where it faces the radar, and the cyclist appears
# a second time, further away, through the wall bounce (a ghost whose Doppler is
# the bounce path's rate of change).
radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
frames: 5
seed: 23
fidelity: raytrace
targets:
  - type: cyclist
    position_m: [11.0, 0.5, 0.0]
    heading_deg: 180
    speed_mps: 4.17
    wheel_radius_m: 0.34
    n_spokes: 32
    gear_ratio: 2.6
environment:
  ground: {height_m: 0.0, material: asphalt}
  walls:
    # runs along x at y = 2.5 m, from x = 1 m to 21 m, 3 m high
    - {position_m: [11.0, 2.5, 1.5], size_m: [20.0, 3.0], material: concrete, thickness_m: 0.2}
noise: {thermal: true}
