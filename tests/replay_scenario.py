"""A small 3D scenario for the replay tests: a head-on pair that loses separation (level-0
pilots do not avoid), a climbing aircraft, a late entry and a UAS on a two-leg plan."""

SCENARIO_3D = """framework: 3d
name: replay-test
t_max_s: 600
seed: 5
level_mix: [1.0, 0.0, 0.0]
saa: {method: saa1}
aircraft:
  - {kind: manned, label: HEAD1, east_nm: -40, north_nm: 0, alt_ft: 30000, speed_kt: 420,
     heading_deg: 90}
  - {kind: manned, label: HEAD2, east_nm: 40, north_nm: 1, alt_ft: 30700, speed_kt: 380,
     heading_deg: 270}
  - {kind: manned, label: CLIMB, east_nm: -60, north_nm: -50, alt_ft: 20000, speed_kt: 300,
     heading_deg: 45, vrate_fpm: 1500, level: 0}
  - {kind: manned, label: LATE, east_nm: 80, north_nm: 60, alt_ft: 36000, speed_kt: 450,
     heading_deg: 200, t_start_s: 120}
  - kind: uas
    label: UAS1
    east_nm: 0
    north_nm: -70
    alt_ft: 25000
    speed_kt: 340
    waypoints:
      - {east_nm: 20, north_nm: -20, alt_ft: 26000}
      - {east_nm: 0, north_nm: 40, alt_ft: 26000}
"""
