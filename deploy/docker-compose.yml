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
# Profiles (`vitastar up --profile NAME` starts the same services as local processes):
#   standalone - everything on one machine, guidance on CPU: router, map-ingest, astar-search,
#                guidance-cpu, mock-robot
#   router     - the router the GPU box and the robots connect to (port 7447)
#   gpu-box    - the offboard machine: map-ingest, guidance-inference on CUDA and astar-search,
#                side by side, so guidance (2 bytes a cell, 1.15 MB at 760x760) never leaves
#                the box; maps go to it once per revision
#   onboard    - the robot's computer: the mock robot (the ROS robot adapter replaces it on a
#                real robot); its link carries only goals, poses, status and plans (about
#                10 KB a plan: docs/deployment.md, "The split over a real link")
# Every service connects to the router at VITASTAR_ROUTER (default tcp/router:7447, the router
# of this file) explicitly; there is no multicast in Docker networks, and every message goes
# through the router, where the access control sees it. Nothing waits for a service of another
# profile: every service retries its router until it answers.
#
#   docker compose -f deploy/docker-compose.yml --profile standalone up      # one machine, CPU
#   docker compose -f deploy/docker-compose.yml --profile router up          # the router host
#   VITASTAR_ROUTER=tcp/router.lab:7447 \
#     docker compose -f deploy/docker-compose.yml --profile gpu-box up       # on the GPU box
#   VITASTAR_ROUTER=tcp/router.lab:7447 \
#     docker compose -f deploy/docker-compose.yml --profile onboard up       # on the robot
# The GPU box and the robot need the router host's deploy/secrets/credentials (each service
# reads only its own identity's file; the healthchecks read user.json5).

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
  volumes:
    - ./zenoh:/etc/vitastar/zenoh:ro
    - ./secrets/credentials:/etc/vitastar/credentials:ro

services:
  router:
    <<: *service
    profiles: ["router", "standalone"]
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
    profiles: ["gpu-box", "standalone"]
    command: ["map-ingest", "-c", "/etc/vitastar/credentials/map-ingest.json5", "-e", "${VITASTAR_ROUTER:-tcp/router:7447}"]
    env_file: config/map-ingest.env
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "map-ingest", "-c", "/etc/vitastar/credentials/user.json5", "-e", "${VITASTAR_ROUTER:-tcp/router:7447}"]
      interval: 10s
      timeout: 5s
      retries: 3

  astar-search:
    <<: *service
    profiles: ["gpu-box", "standalone"]
    command: ["astar-search", "-c", "/etc/vitastar/credentials/astar-search.json5", "-e", "${VITASTAR_ROUTER:-tcp/router:7447}"]
    env_file: config/astar-search.env
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "astar-search", "-c", "/etc/vitastar/credentials/user.json5", "-e", "${VITASTAR_ROUTER:-tcp/router:7447}"]
      interval: 10s
      timeout: 5s
      retries: 3

  guidance-cpu:
    <<: *service
    profiles: ["standalone"]
    command: ["guidance-inference", "-c", "/etc/vitastar/credentials/guidance-inference.json5", "-e", "${VITASTAR_ROUTER:-tcp/router:7447}"]
    env_file: config/guidance-inference.env
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "guidance-inference", "-c", "/etc/vitastar/credentials/user.json5", "-e", "${VITASTAR_ROUTER:-tcp/router:7447}"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 30s

  mock-robot:
    <<: *service
    profiles: ["onboard", "standalone"]
    command:
      - mock-robot
      - -c
      - /etc/vitastar/credentials/mock.json5
      - -e
      - ${VITASTAR_ROUTER:-tcp/router:7447}
      - --robot-id
      - mock
      - --map
      - office01
      - --start=-5.0,-5.0,0
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "mock-robot", "-c", "/etc/vitastar/credentials/user.json5", "-e", "${VITASTAR_ROUTER:-tcp/router:7447}"]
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
