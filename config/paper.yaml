# Parameters for the four nodes on the packaged paper scenario.
#   ros2 run search_planner belief_server --ros-args --params-file config/paper.yaml
/**:
  ros__parameters:
    scenario: paper
belief_server:
  ros__parameters:
    state_file: ""            # e.g. /var/lib/search_planner/belief.npz to survive restarts
    publish_period: 0.02      # s between publications of a batch of detections
    reset_state: false        # true: start from the prior, keeping the old state_file as a .bak
    dedup_window: 10000       # identities of applied detections remembered per topic (resends)
characterization_planner:
  ros__parameters:
    method: proposed          # proposed | entropy | lawnmower | no-env
    replan_on_update: false   # true: re-plan in flight on every belief change and completed pass
    plan_on_start: false      # true: count as triggered from the start (plan before any <vehicle>/plan call)
    seed: 0
    exact: false              # exact Pbar (enumeration) instead of sampling
search_planner:
  ros__parameters:
    mode: separate            # separate | combined
    method: proposed
    replan_on_update: false   # true: re-plan in flight on every belief change and completed pass
    plan_on_start: false      # true: count as triggered from the start (plan before any <vehicle>/plan call)
simulated_sensor:
  ros__parameters:
    mode: separate
    seed: 0
    rate: 0.0                 # with speed 0: detections per second; 0 = as fast as possible
    speed: 0.0                # cells per second each vehicle flies (poses on <vehicle>/pose); 0 = at once
