# Mutual TLS instead of passwords: the same router, access control and roles
# (zenoh/router-acl.json5), each identity named by its certificate's common name. Make the CA
# and the certificates once (DIR is mounted at /etc/vitastar/tls):
#
#   deploy/make-certs.sh --mount /etc/vitastar/tls --host router --host robot.local deploy/tls
#
# then add this file to the compose command:
#
#   docker compose -f deploy/docker-compose.yml -f deploy/docker-compose.tls.yml --profile onboard up
#
# Tools and Python use deploy/tls/user.json5 (or operator.json5) with the paths of deploy/tls;
# make a set for a host outside the containers with `--mount` left out.

x-tls-volumes: &tls-volumes
  - ./zenoh:/etc/vitastar/zenoh:ro
  - ./tls:/etc/vitastar/tls:ro

services:
  router:
    volumes: *tls-volumes
    command:
      - vitastar-router
      - -c
      - /etc/vitastar/zenoh/router-acl.json5
      - --cfg
      - 'listen/endpoints:["tls/0.0.0.0:7447"]'
      # Certificates instead of passwords: no user/password dictionary.
      - --cfg
      - "transport/auth/usrpwd/dictionary_file:null"
      - --cfg
      - 'transport/link/tls:{root_ca_certificate: "/etc/vitastar/tls/ca.pem", listen_private_key: "/etc/vitastar/tls/router.key", listen_certificate: "/etc/vitastar/tls/router.pem", enable_mtls: true}'
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "router", "-c", "/etc/vitastar/tls/user.json5", "-e", "tls/localhost:7447"]

  map-ingest:
    volumes: *tls-volumes
    command: ["map-ingest", "-c", "/etc/vitastar/tls/map-ingest.json5", "-e", "${VITASTAR_ROUTER:-tls/router:7447}"]
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "map-ingest", "-c", "/etc/vitastar/tls/user.json5", "-e", "${VITASTAR_ROUTER:-tls/router:7447}"]

  astar-search:
    volumes: *tls-volumes
    command: ["astar-search", "-c", "/etc/vitastar/tls/astar-search.json5", "-e", "${VITASTAR_ROUTER:-tls/router:7447}"]
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "astar-search", "-c", "/etc/vitastar/tls/user.json5", "-e", "${VITASTAR_ROUTER:-tls/router:7447}"]

  guidance-cpu:
    volumes: *tls-volumes
    command: ["guidance-inference", "-c", "/etc/vitastar/tls/guidance-inference.json5", "-e", "${VITASTAR_ROUTER:-tls/router:7447}"]
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "guidance-inference", "-c", "/etc/vitastar/tls/user.json5", "-e", "${VITASTAR_ROUTER:-tls/router:7447}"]

  mock-robot:
    volumes: *tls-volumes
    command:
      - mock-robot
      - -c
      - /etc/vitastar/tls/mock.json5
      - -e
      - ${VITASTAR_ROUTER:-tls/router:7447}
      - --robot-id
      - mock
      - --map
      - office01
      - --start=-5.0,-5.0,0
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "mock-robot", "-c", "/etc/vitastar/tls/user.json5", "-e", "${VITASTAR_ROUTER:-tls/router:7447}"]

  guidance-gpu:
    volumes: *tls-volumes
    command:
      - guidance-inference
      - -c
      - /etc/vitastar/tls/guidance-inference.json5
      - -e
      - ${VITASTAR_ROUTER:-tls/router:7447}
    healthcheck:
      test: ["CMD", "vitastar", "query", "alive", "guidance-inference", "-c", "/etc/vitastar/tls/user.json5", "-e", "${VITASTAR_ROUTER:-tls/router:7447}"]
