# ViT-A* as containers. Validate with `docker-compose -f deploy/docker-compose.yml config`.
#
# Profiles:
#   onboard  - the robot's computer: map-ingest, astar-search, guidance on CPU and a mock robot
#              (the ROS robot adapter replaces the mock on a real robot)
#   gpu-box  - an offboard GPU machine: guidance-inference on CUDA
# The router runs in every profile. Every service connects to its router explicitly
# (tcp/router:7447); there is no multicast in Docker networks. On the robot, astar-search and
# guidance-cpu are peers (zenoh/peer.json5) that link to each other directly for the guidance
# maps, which cross in shared memory (the two share one IPC namespace); the other services are
# clients (zenoh/client.json5).
#
#   docker compose -f deploy/docker-compose.yml --profile onboard up          # one machine, CPU
#   docker compose -f deploy/docker-compose.yml --profile gpu-box up          # on the GPU box
#   VITASTAR_UPLINK='["tcp/gpu-box.local:7447"]' \
#     docker compose -f deploy/docker-compose.yml --profile onboard up        # robot, using the GPU box
# The router links to the routers named in VITASTAR_UPLINK (a JSON list of endpoints).

x-service: &service
  image: ${VITASTAR_IMAGE:-vitastar:latest}
  build:
    context: ..
    dockerfile: deploy/Dockerfile
  restart: unless-stopped
  init: true
  stop_signal: SIGTERM
  stop_grace_period: 10s
  depends_on:
    router:
      condition: service_healthy
  volumes:
    - ./zenoh:/etc/vitastar/zenoh:ro

services:
  router:
    <<: *service
    depends_on: {}
    command:
      - vitastar-router
      - -c
      - /etc/vitastar/zenoh/router.json5
      - --cfg
      - "connect/endpoints:${VITASTAR_UPLINK:-[]}"
    ports:
      - "7447:7447"
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "router", "-e", "tcp/127.0.0.1:7447"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 5s

  map-ingest:
    <<: *service
    profiles: ["onboard"]
    command: ["map-ingest", "-c", "/etc/vitastar/zenoh/client.json5"]
    env_file: config/map-ingest.env
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "map-ingest", "-e", "tcp/router:7447"]
      interval: 10s
      timeout: 5s
      retries: 3

  astar-search:
    <<: *service
    profiles: ["onboard"]
    command: ["astar-search", "-c", "/etc/vitastar/zenoh/peer.json5"]
    env_file: config/astar-search.env
    # Its /dev/shm is shared with guidance-cpu: Zenoh hands the guidance maps over in shared
    # memory (without it, they go over the TCP link, same results, a few ms slower).
    ipc: shareable
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "astar-search", "-e", "tcp/router:7447"]
      interval: 10s
      timeout: 5s
      retries: 3

  guidance-cpu:
    <<: *service
    profiles: ["onboard"]
    command: ["guidance-inference", "-c", "/etc/vitastar/zenoh/peer.json5"]
    env_file: config/guidance-inference.env
    ipc: "service:astar-search"
    depends_on:
      router:
        condition: service_healthy
      astar-search:
        condition: service_started
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "guidance-inference", "-e", "tcp/router:7447"]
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
      - /etc/vitastar/zenoh/client.json5
      - --robot-id
      - mock
      - --map
      - office01
      - --start=-5.0,-5.0,0
    depends_on:
      astar-search:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "mock-robot", "-e", "tcp/router:7447"]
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
    command: ["guidance-inference", "-c", "/etc/vitastar/zenoh/client.json5"]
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
      test: ["CMD", "vitastar", "query", "alive", "guidance-inference", "-e", "tcp/router:7447"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 30s
