image: paper_tune_hard_02.png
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
targets: paper_tune_hard_02_targets.csv
seed: 3102
name: paper_tune_hard_02
