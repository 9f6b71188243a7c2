# A cyclist riding towards the radar beside a concrete wall (2 m to its left). The
# wall returns a static line at 2.5 m (its point facing the radar at normal
# incidence), and the cyclist appears again further away through the wall bounce:
# ghosts at (|p| + |p'|) / 2 and |p'|, p' the cyclist mirrored in the wall, each with
# the Doppler of its own bounce path. The rough road adds diffuse clutter at zero
# Doppler at every range.
radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
frames: 5
seed: 23
backend: raytrace   # what computes the paths (auto: the image method from tolerance_db 0.85, its measured error)
fidelity: auto      # the level and the re-tracing interval from the error budget (tolerance_db, 0.5 dB)
targets:
  - type: cyclist
    position_m: [9.0, 0.5, 0.0]
    heading_deg: 180
    speed_mps: 4.17
    wheel_radius_m: 0.34
    n_spokes: 32
    gear_ratio: 2.6
environment:
  # rough asphalt: 4 % of the reflected energy scattered diffusely (S = 0.2): road clutter
  ground: {height_m: 0.0, material: asphalt, scattering_coefficient: 0.2}
  walls:
    # runs along x at y = 2.5 m, from x = -1 m to 21 m, 3 m high
    - {position_m: [10.0, 2.5, 1.5], size_m: [22.0, 3.0], material: concrete, thickness_m: 0.2}
raytrace:
  samples_per_point: 500        # large planar surfaces: every path is found from 300 rays per point up
  clutter_diffuse: true
noise: {thermal: true}
# Sionna RT's coefficients are float32 on a CPU: synthesising them in float64 changes
# the map by 4e-6 dB and costs 9 % more (benchmarks/precision.py)
precision: float32
