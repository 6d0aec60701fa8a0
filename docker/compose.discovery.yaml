# The discovery-server variant of docker/compose.yaml, for networks without multicast: a Fast
# DDS discovery server (`fastdds discovery`, from the image's fastdds-tools) at a fixed address,
# and ROS_DISCOVERY_SERVER (Fast DDS's own variable) pointing every participant at it, so they
# find each other through the server instead of multicast. docs/deploy.md.
#
#   docker-compose -f docker/compose.yaml -f docker/compose.discovery.yaml up -d

# The server's address on the deployment's network (docker/compose.yaml's subnet) and port.
x-discovery-environment: &discovery-environment
  ISAC_DDS_TRANSPORT: udp
  ROS_DISCOVERY_SERVER: 172.29.42.2:11811

services:
  discovery:
    image: ${ISAC_IMAGE:-localhost/isac-twin:latest}
    restart: unless-stopped
    ulimits:
      nofile: {soft: 4096, hard: 4096}
      nproc: {soft: 4096, hard: 4096}
    command: [fastdds, discovery, -i, "0", -l, 172.29.42.2, -p, "11811"]
    networks:
      isac:
        ipv4_address: 172.29.42.2
  twin:
    depends_on: [discovery]
    environment: *discovery-environment
  uav0:
    environment: *discovery-environment
  uav1:
    environment: *discovery-environment
  uav2:
    environment: *discovery-environment
  uav3:
    environment: *discovery-environment
  uav4:
    environment: *discovery-environment
