image: easy_03.png
resolution: 0.25
origin:
- 0.0
- 0.0
- 0.0
mode: raw
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
labels:
  sand: 0
  hard: 1
  coral: 2
targets: easy_03_targets.csv
seed: 103
name: easy_03
