# syntax=docker/dockerfile:1
# One image for every ViT-A* service; the compose file picks the binary by `command`.
#   docker build -f deploy/Dockerfile -t vitastar:latest .
# Every binary has the TCP and TLS links (mutual TLS: docker-compose.tls.yml).
# GPU box image (tract CUDA runtime for guidance-inference):
#   docker build -f deploy/Dockerfile --build-arg FEATURES=guidance-inference/cuda -t vitastar:cuda .

FROM rust:1.95-bookworm AS build
ARG FEATURES=""
WORKDIR /src
COPY . .
RUN cargo build --release --locked \
        -p vitastar-svc -p map-ingest -p astar-search -p guidance-inference -p mock-robot -p vitastar \
        ${FEATURES:+--features "$FEATURES"} \
 && mkdir -p /out \
 && for b in vitastar-router map-ingest astar-search guidance-inference mock-robot vitastar; do \
        strip -o /out/$b target/release/$b; \
    done

FROM debian:bookworm-slim AS runtime
RUN useradd --system --no-create-home vitastar
COPY --from=build /out/ /usr/local/bin/
COPY maps /opt/vitastar/maps
COPY models /opt/vitastar/models
COPY deploy/zenoh /etc/vitastar/zenoh
ENV RUST_LOG=info
EXPOSE 7447/tcp
USER vitastar
# Services stop cleanly on SIGTERM (docker stop): they undeclare their liveliness token first.
# The secure router: it reads /etc/vitastar/credentials/users.txt (see docker-compose.yml).
CMD ["vitastar-router", "-c", "/etc/vitastar/zenoh/router-acl.json5"]
