# yaml-language-server: $schema=./scenario.schema.json
# The paper's numerical illustration (§VII): sensors, region distributions, losses and budgets
# as published. The paper's region figure is not available; this 10x10 layout is a
# reconstruction that honours what its text states (see docs/scenarios.md).
name: paper
grid: {rows: 10, cols: 10, resolution: 10.0, origin: [0.0, 0.0], frame_id: map}
objects: {max_count: 2}
environments:
  - {name: w1, detection: 0.65, false_alarm: 0.40}
  - {name: w2, detection: 0.80, false_alarm: 0.30}
  - {name: w3, detection: 0.95, false_alarm: 0.05}
environment_sensor: {accuracy: [0.90, 0.92, 0.94]}
regions:
  A1: [1.00, 0.00, 0.00]
  A2: [0.15, 0.20, 0.65]
  A3: [0.40, 0.30, 0.30]
  A4: [0.15, 0.80, 0.05]
  A5: [0.05, 0.05, 0.90]
layout:
  - "A1 A1 A1 A1 A1 A1 A1 A1 A1 A1"
  - "A1 A1 A1 A3 A3 A3 A3 A1 A1 A1"
  - "A3 A3 A3 A3 A3 A3 A3 A3 A3 A3"
  - "A3 A3 A4 A4 A4 A4 A4 A4 A3 A3"
  - "A4 A4 A4 A2 A2 A2 A2 A4 A4 A4"
  - "A2 A2 A2 A2 A5 A5 A2 A2 A2 A2"
  - "A2 A2 A5 A5 A5 A5 A5 A5 A2 A2"
  - "A5 A5 A5 A5 A5 A5 A5 A5 A5 A5"
  - "A4 A4 A5 A5 A5 A5 A5 A5 A4 A4"
  - "A4 A4 A4 A4 A4 A4 A4 A4 A4 A4"
loss: {over: 3.0, under: 1.0, unsearched_weight: 0.0}
missions:
  search:           {budget: 60, start: {row: 0, side: west}, max_visits: 3}
  characterization: {budget: 35, start: {row: 0, side: west}, max_visits: 1}
  combined:         {budget: 60, start: {row: 0, side: west}, max_visits: 3}
characterization_trials: 20
entropy_beta: 0.5
seed: 0
