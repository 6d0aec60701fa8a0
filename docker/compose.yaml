# The twin and agents for the five UAVs as containers of the one isac-twin image
# (docker/Dockerfile), on a network of their own, with DDS over UDP (ISAC_DDS_TRANSPORT=udp:
# shared memory would strand peers in other containers) and discovery by multicast on that
# network. The twin steps in real time with the shipped swarm (models/paper.pt) and serves
# its HTTP API and dashboard on 127.0.0.1:${ISAC_PORT:-8080} of the host. docs/deploy.md.
#
#   podman --runtime runc build -f docker/Dockerfile -t localhost/isac-twin .
#   docker-compose -f docker/compose.yaml up -d      (or podman-compose; docker compose)
#   docker-compose -f docker/compose.yaml -f docker/compose.discovery.yaml up -d
#                                                    (a Fast DDS discovery server, no multicast)
#
# The twin answers Host names it knows (against DNS rebinding): its own addresses (it binds
# 0.0.0.0), localhost, `twin` (other containers on this network) and ${ISAC_ALLOW_HOST}, a
# name the host is reached by (e.g. behind a proxy); others get 421.
# The twin's health check is GET /readyz: healthy once every UAV's agent answers the steps.
# The agents therefore wait for the twin to start, not to be healthy (it cannot be healthy
# before they join); DDS discovery lets either side come first.
# Variables: ISAC_IMAGE, ISAC_PORT, ISAC_DOMAIN, ISAC_SEED, ISAC_CONFIG, ISAC_CHECKPOINT,
# ISAC_ALLOW_HOST.

# What every service shares: the image, lowered limits (podman on these machines needs them),
# the DDS transport.
x-isac: &isac
  image: ${ISAC_IMAGE:-localhost/isac-twin:latest}
  restart: unless-stopped
  ulimits:
    nofile: {soft: 4096, hard: 4096}
    nproc: {soft: 4096, hard: 4096}
  environment: &isac-environment
    ISAC_DDS_TRANSPORT: udp
  networks: [isac]

# One agent per UAV: the shipped checkpoint, the twin's domain and scenario.
x-agent: &agent
  <<: *isac
  depends_on:
    twin:
      condition: service_started

services:
  twin:
    <<: *isac
    command:
      - twin
      - --config
      - ${ISAC_CONFIG:-config/paper.json}
      - --domain
      - "${ISAC_DOMAIN:-42}"
      - --seed
      - "${ISAC_SEED:-1}"
      - --realtime
      - --http
      - 0.0.0.0:8080
      - --allow-host
      - twin
      - --allow-host
      - ${ISAC_ALLOW_HOST:-localhost}
      - --label
      - marl (${ISAC_CHECKPOINT:-models/paper.pt}, in containers)
    ports:
      - "127.0.0.1:${ISAC_PORT:-8080}:8080"
    volumes:
      - twin-runs:/opt/isac/runs
    healthcheck:
      test: ["CMD", "/opt/isac/bin/entrypoint", "readyz", "8080"]
      interval: 5s
      timeout: 6s
      retries: 12
      start_period: 20s

  uav0:
    <<: *agent
    command: [agent, --checkpoint, "${ISAC_CHECKPOINT:-models/paper.pt}", --domain, "${ISAC_DOMAIN:-42}", --uav, "0"]
  uav1:
    <<: *agent
    command: [agent, --checkpoint, "${ISAC_CHECKPOINT:-models/paper.pt}", --domain, "${ISAC_DOMAIN:-42}", --uav, "1"]
  uav2:
    <<: *agent
    command: [agent, --checkpoint, "${ISAC_CHECKPOINT:-models/paper.pt}", --domain, "${ISAC_DOMAIN:-42}", --uav, "2"]
  uav3:
    <<: *agent
    command: [agent, --checkpoint, "${ISAC_CHECKPOINT:-models/paper.pt}", --domain, "${ISAC_DOMAIN:-42}", --uav, "3"]
  uav4:
    <<: *agent
    command: [agent, --checkpoint, "${ISAC_CHECKPOINT:-models/paper.pt}", --domain, "${ISAC_DOMAIN:-42}", --uav, "4"]

networks:
  # The deployment's own network; the discovery variant gives its server a fixed address here.
  isac:
    ipam:
      config:
        - subnet: 172.29.42.0/24

volumes:
  # The twin's store (runs, episodes, jobs): kept across restarts.
  twin-runs:
