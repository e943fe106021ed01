# yaml-language-server: $schema=./scenario.schema.json
# A real-looking survey box (docs/scenarios.md "survey_box", docs/survey-areas.md): 100x100 cells of
# 25 m rotated 30 degrees, an irregular area, a no-go zone over its east edge, launch and recovery
# points, on a GeoTIFF prior (the paper's five region distributions, nodata outside the area).
# survey_box_prior.tif and the polygons come from make_survey_box.py (next to this file).
name: survey_box
grid: {rows: 100, cols: 100, resolution: 25.0, origin: [500000.0, 4700000.0], rotation: 30.0, crs: 32619,
       frame_id: map}
objects: {max_count: 2}
environments:
  - {name: w1, detection: 0.65, false_alarm: 0.40}
  - {name: w2, detection: 0.80, false_alarm: 0.30}
  - {name: w3, detection: 0.95, false_alarm: 0.05}
environment_sensor: {accuracy: [0.90, 0.92, 0.94]}
environment_prior: {geotiff: survey_box_prior.tif}
area:                                          # map coordinates: metres from the grid origin
  exterior: [[83.9, 169.7], [1250.9, 768.4], [1899.7, 1379.7], [1546.9, 2180.6], [984.2, 2860.3],
             [348.9, 2975.6], [-571.1, 2479.1], [-894.0, 1943.4], [-565.0, 1108.5]]
no_go:
  - exterior: [[1327.9, 1930.0], [1776.7, 2122.7], [1526.7, 2555.7], [1213.3, 2308.4], [1193.6, 2077.6]]
missions:
  search:           {budget: 2000, start: {row: 4, side: west}, end: {row: 0, col: 5}, max_visits: 3}
  characterization: {budget: 300, start: {row: 50, side: west}, end: {row: 50, col: -1}, max_visits: 1}
  combined:         {budget: 2000, start: {row: 4, side: west}, end: {row: 0, col: 5}, max_visits: 3}
characterization_trials: 20
entropy_beta: 0.5
seed: 0
