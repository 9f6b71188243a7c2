# The paper's randomised recordings (scenes/paper_dataset.yaml) over a concrete
# ground and beside a concrete wall, ray traced with Sionna RT: every sequence has
# the four ground paths of each limb and spoke, wall ghosts, the static returns of
# the wall and the ground, and diffuse clutter from the slightly rough concrete.
# One trace per frame (kinematic extrapolation: 0.01-0.07 dB against tracing every
# chirp, benchmarks/raytrace_retrace.py). `--n-sequences 4` (20 frames) took 65 s on
# a 2-core CPU, including one JIT compilation per number of scattering points.
radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
frames: 5
n_sequences: 50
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
backend: raytrace
fidelity: auto
environment:
  ground: {height_m: 0.0, material: concrete, scattering_coefficient: 0.1}
  walls:
    - {position_m: [7.0, 4.5, 1.5], size_m: [16.0, 3.0], material: concrete}
raytrace:
  retrace_every_chirps: 128
  samples_per_point: 2000       # large planar surfaces: every path is found from 300 rays per point up
  clutter_diffuse: true
