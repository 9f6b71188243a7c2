# The paper's population in many streets: every 5 sequences share one place drawn from the
# distributions below (issue 31, item 2), so 1 000 sequences visit 200 places, each
# reproducible from (seed, place) and stored in its sequences' scenes as a plain environment.
# `fmcw-sim info scenes/streets_dataset.yaml` says how many places a config gives.
#
# The street runs along the radar's line of sight (+x; left is +y). Why these ranges: a
# pavement or road surface (concrete, the project's asphalt) slightly rough to rough
# (scattering coefficient 0-0.3); 0-2 building fronts 3-9 m to the side, 6-20 m long, 2.5-6 m
# high, of concrete, glass (shop fronts) or wood, up to 10 deg off the street's line; 0-4
# cars (metal boxes of 3.8-4.9 x 1.7-1.9 x 1.4-1.7 m, the sizes of European small to
# mid-size cars) parked at a kerb 1.5-3 m to the side with 0.5-4 m gaps; 0-3 posts (lamp
# posts, sign posts, bollards: 4-12 cm radius, 1-5 m high, metal) 1-4 m to the side; the
# radar 0.5-1.5 m above the ground (a bumper to a tripod) pitched +-5 deg. Objects that would
# stand over the radar or through each other are drawn again (walls may meet).
radar: {preset: tef810x-paper, position_m: [0, 0, 1], antenna_pattern: gaussian, azimuth_beamwidth_deg: 120.0,
        elevation_beamwidth_deg: 30.0}
frames: 5
n_sequences: 1000
sequences_per_place: 5
seed: 2041
backend: raytrace
fidelity: chirp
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
  speed_mps: {uniform: [2.0, 6.0]}
  rider_height_m: {normal: [1.75, 0.08], clip: [1.55, 2.0]}
  wheel_radius_m: 0.34
  n_spokes: 32
  gear_ratio: {uniform: [1.8, 3.2]}
  coasting: 0.2
noise: {thermal: true}
environment:
  ground:
    material: {choice: [concrete, asphalt]}
    scattering_coefficient: {uniform: [0.0, 0.3]}
  walls:
    count: {min: 0, max: 2}
    side: both
    distance_m: {uniform: [3.0, 9.0]}
    along_m: {uniform: [2.0, 14.0]}
    yaw_deg: {uniform: [-10.0, 10.0]}
    length_m: {uniform: [6.0, 20.0]}
    height_m: {uniform: [2.5, 6.0]}
    material: {choice: [concrete, glass, wood]}
  cars:
    count: {min: 0, max: 4}
    side: both
    kerb_m: {uniform: [1.5, 3.0]}
    start_m: {uniform: [0.5, 5.0]}
    gap_m: {uniform: [0.5, 4.0]}
    length_m: {uniform: [3.8, 4.9]}
    width_m: {uniform: [1.7, 1.9]}
    height_m: {uniform: [1.4, 1.7]}
    material: metal
  poles:
    count: {min: 0, max: 3}
    side: both
    distance_m: {uniform: [1.0, 4.0]}
    along_m: {uniform: [1.0, 15.0]}
    radius_m: {uniform: [0.04, 0.12]}
    height_m: {uniform: [1.0, 5.0]}
    material: metal
  radar: {height_m: {uniform: [0.5, 1.5]}, pitch_deg: {uniform: [-5.0, 5.0]}}
raytrace:
  retrace_every_chirps: 128
  samples_per_point: 2000
  clutter_diffuse: true
