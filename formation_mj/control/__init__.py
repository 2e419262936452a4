"""What a follower knows, computes and sends: topology, broadcasts, the feasible reference, the yaw laws, the network and the leader."""
