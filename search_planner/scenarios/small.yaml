# yaml-language-server: $schema=./scenario.schema.json
# A small 3x4 scenario with two seabed types: quick to plan exactly and to enumerate.
name: small
grid: {rows: 3, cols: 4, resolution: 5.0, origin: [0.0, 0.0], frame_id: map}
objects: {max_count: 1, prior: [0.6, 0.4]}
environments:
  - {name: mud, detection: 0.6, false_alarm: 0.3}
  - {name: sand, detection: 0.9, false_alarm: 0.1}
environment_sensor: {accuracy: [0.85, 0.9]}
regions:
  M: [0.9, 0.1]
  S: [0.2, 0.8]
  U: [0.5, 0.5]
layout:
  - "M M U S"
  - "U S S M"
  - "S U M M"
missions:
  search:           {budget: 14, start: {row: 0, side: west}, max_visits: 2}
  characterization: {budget: 9, start: {row: 0, side: west}}
  combined:         {budget: 14, start: {row: 0, side: west}, max_visits: 2}
characterization_trials: 50
