# One container per node, as on a real robot stack; DDS between containers on the
# host network. Not run on the development machines (no Docker engine there).
#   docker compose -f docker/compose.yaml up
x-nermo: &nermo
  image: nermo-stack
  build: {context: .., dockerfile: docker/Dockerfile}
  network_mode: host
  ipc: host
  environment:
    ROS_DOMAIN_ID: "42"
    ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST

services:
  sim:
    <<: *nermo
    # the clock starts once the three listeners subscribe (containers start in any order), as in
    # the launch file and ./nermo up
    command: [run, nermo_sim, sim_node, --ros-args, -p, "terrain:=ramp:slope_deg=10",
              -p, "wait_for_nodes:=[perception_node,policy_node,decoder_node]"]
  perception:
    <<: *nermo
    command: [run, nermo_perception, perception_node, --ros-args, -p, use_sim_time:=true]
  decoder:
    <<: *nermo
    # the policy is named here too so that the decoder walks the gait it was trained with
    command: [run, nermo_policy, decoder_node, --ros-args, -p, use_sim_time:=true,
              -p, "terrain:=ramp:slope_deg=10", -p, "policy:=/opt/nermo/policies/ramp10"]
  policy:
    <<: *nermo
    command: [run, nermo_policy, policy_node, --ros-args, -p, use_sim_time:=true,
              -p, "policy:=/opt/nermo/policies/ramp10"]
