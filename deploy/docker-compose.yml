# ViT-A* as containers. Validate with `docker-compose -f deploy/docker-compose.yml config`.
#
# Secure by default: the router (zenoh/router-acl.json5) refuses sessions without credentials
# and gives each identity only what its role needs (the roles are listed in that file). Make the
# credentials once, before the first `up` (they stay valid across restarts):
#
#   vitastar credentials --out deploy/secrets            # passwords and client configs, 0600
#
# Every service connects with its own identity (-c /etc/vitastar/credentials/<identity>.json5);
# tools and Python use deploy/secrets/credentials/user.json5 or operator.json5 (with
# `-e tcp/<host>:7447` from another machine). Mutual TLS instead of passwords: see
# docker-compose.tls.yml.
#
# Profiles:
#   onboard  - the robot's computer: router, map-ingest, astar-search, guidance on CPU and a mock
#              robot (the ROS robot adapter replaces the mock on a real robot)
#   gpu-box  - an offboard GPU machine: guidance-inference on CUDA, connected to the robot's
#              router at VITASTAR_ROUTER (default tcp/router:7447, the router of this file)
# Every service connects to its router explicitly; there is no multicast in Docker networks, and
# every message goes through the router, where the access control sees it.
#
#   docker compose -f deploy/docker-compose.yml --profile onboard up          # one machine, CPU
#   docker compose -f deploy/docker-compose.yml --profile onboard --profile gpu-box up   # + GPU
#   VITASTAR_ROUTER=tcp/robot.local:7447 \
#     docker compose -f deploy/docker-compose.yml --profile gpu-box up        # on the GPU box
# The GPU box needs guidance-inference.json5 and user.json5 of the robot's deploy/secrets/credentials.

x-service: &service
  image: ${VITASTAR_IMAGE:-vitastar:latest}
  build:
    context: ..
    dockerfile: deploy/Dockerfile
  restart: unless-stopped
  # The owner of deploy/secrets and deploy/tls (the credentials are 0600): uid:gid.
  user: ${VITASTAR_USER:-1000:1000}
  init: true
  stop_signal: SIGTERM
  stop_grace_period: 10s
  depends_on:
    router:
      condition: service_healthy
  volumes:
    - ./zenoh:/etc/vitastar/zenoh:ro
    - ./secrets/credentials:/etc/vitastar/credentials:ro

services:
  router:
    <<: *service
    profiles: ["onboard"]
    depends_on: {}
    command: ["vitastar-router", "-c", "/etc/vitastar/zenoh/router-acl.json5"]
    ports:
      - "7447:7447"
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "router", "-c", "/etc/vitastar/credentials/user.json5", "-e", "tcp/127.0.0.1:7447"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 5s

  map-ingest:
    <<: *service
    profiles: ["onboard"]
    command: ["map-ingest", "-c", "/etc/vitastar/credentials/map-ingest.json5"]
    env_file: config/map-ingest.env
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "map-ingest", "-c", "/etc/vitastar/credentials/user.json5"]
      interval: 10s
      timeout: 5s
      retries: 3

  astar-search:
    <<: *service
    profiles: ["onboard"]
    command: ["astar-search", "-c", "/etc/vitastar/credentials/astar-search.json5"]
    env_file: config/astar-search.env
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "astar-search", "-c", "/etc/vitastar/credentials/user.json5"]
      interval: 10s
      timeout: 5s
      retries: 3

  guidance-cpu:
    <<: *service
    profiles: ["onboard"]
    command: ["guidance-inference", "-c", "/etc/vitastar/credentials/guidance-inference.json5"]
    env_file: config/guidance-inference.env
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "guidance-inference", "-c", "/etc/vitastar/credentials/user.json5"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 30s

  mock-robot:
    <<: *service
    profiles: ["onboard"]
    command:
      - mock-robot
      - -c
      - /etc/vitastar/credentials/mock.json5
      - --robot-id
      - mock
      - --map
      - office01
      - --start=-5.0,-5.0,0
    depends_on:
      astar-search:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "mock-robot", "-c", "/etc/vitastar/credentials/user.json5"]
      interval: 10s
      timeout: 5s
      retries: 3

  guidance-gpu:
    <<: *service
    image: ${VITASTAR_CUDA_IMAGE:-vitastar:cuda}
    build:
      context: ..
      dockerfile: deploy/Dockerfile
      args:
        FEATURES: guidance-inference/cuda
    profiles: ["gpu-box"]
    depends_on: {}
    command:
      - guidance-inference
      - -c
      - /etc/vitastar/credentials/guidance-inference.json5
      - -e
      - ${VITASTAR_ROUTER:-tcp/router:7447}
    env_file: config/guidance-inference.env
    environment:
      VITASTAR_DEVICE: cuda
    deploy:
      resources:
        reservations:
          devices:
            - driver: nvidia
              count: 1
              capabilities: [gpu]
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "guidance-inference", "-c", "/etc/vitastar/credentials/user.json5", "-e", "${VITASTAR_ROUTER:-tcp/router:7447}"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 30s
