# The isac-twin image: one image for the twin (isac-twin), the UAV agents (isac-agent) and the
# CLI (isac), chosen by the command (docker/entrypoint). Multi-stage: the builder installs the
# build packages through scripts/setup --build-only (so image and README cannot drift) and
# builds with scripts/build (Release, no tests or benchmarks); the runtime stage holds only the
# Debian packages the built programs link against (found with ldd by docker/stage-runtime),
# fastdds-tools (the `fastdds discovery` server), the programs, config/, models/ and the
# dashboard bundle, and runs as the non-root user `isac`. docs/deploy.md, "Containers".
#
#   podman --runtime runc build -f docker/Dockerfile -t localhost/isac-twin .
#   docker build -f docker/Dockerfile --build-arg BASE_IMAGE=debian:bookworm -t isac-twin .
#
# BASE_IMAGE: a Debian bookworm image; localhost/bookworm-base is the debootstrapped one that
# scripts/test-containers imports where no registry is reachable. BUILD_JOBS: compile jobs.
ARG BASE_IMAGE=localhost/bookworm-base

FROM ${BASE_IMAGE} AS builder
ARG BUILD_JOBS=2
COPY scripts/setup /src/scripts/setup
RUN /src/scripts/setup --build-only && rm -rf /var/lib/apt/lists/*
# Only what the build reads (of docs/ the OpenAPI text the API serves; not tests/ or docker/:
# editing those keeps the build cached).
COPY CMakeLists.txt /src/
COPY scripts/build /src/scripts/
COPY agents /src/agents
COPY config /src/config
COPY docs/openapi.json /src/docs/
COPY idl /src/idl
COPY models /src/models
COPY services /src/services
COPY tools /src/tools
COPY web /src/web
WORKDIR /src
# npm ci (the dashboard's packages) needs the registry over HTTPS; behind a proxy with its own
# CA, give that CA bundle as the build secret extra_ca (--secret id=extra_ca,src=FILE): it is
# trusted for this step only and never stored in the image.
RUN --mount=type=secret,id=extra_ca \
    if [ -s /run/secrets/extra_ca ]; then export NODE_EXTRA_CA_CERTS=/run/secrets/extra_ca; fi \
    && ISAC_BUILD_JOBS=${BUILD_JOBS} scripts/build -DISAC_BUILD_TESTS=OFF -DISAC_BUILD_BENCH=OFF
COPY docker/stage-runtime docker/entrypoint /src/docker/
RUN docker/stage-runtime /stage

FROM ${BASE_IMAGE} AS runtime
COPY --from=builder /stage/runtime-packages.txt /opt/isac/runtime-packages.txt
# Documentation, manuals and translations are not installed (a smaller image; nothing runs them).
RUN printf '%s\n' 'path-exclude=/usr/share/doc/*' 'path-exclude=/usr/share/man/*' \
       'path-exclude=/usr/share/info/*' 'path-exclude=/usr/share/locale/*' \
       > /etc/dpkg/dpkg.cfg.d/isac-no-docs \
    && apt-get update -q \
    && DEBIAN_FRONTEND=noninteractive xargs -a /opt/isac/runtime-packages.txt \
       apt-get install -y -q --no-install-recommends \
    && apt-get clean && rm -rf /var/lib/apt/lists/* /var/cache/apt/* /var/log/apt /var/log/dpkg.log \
    && useradd --create-home --home-dir /home/isac --uid 10001 --shell /usr/sbin/nologin isac
COPY --from=builder /stage/opt/isac /opt/isac
# The programs run in /opt/isac, so config/paper.json and models/paper.pt read as in a checkout;
# runs/ (the twin's store, runs/twin by default) is the one folder the user isac writes.
RUN chown isac:isac /opt/isac/runs
ENV PATH=/opt/isac/bin:$PATH \
    ISAC_CONFIG_DIR=/opt/isac/config \
    ISAC_DDS_TRANSPORT=udp
USER isac
WORKDIR /opt/isac
EXPOSE 8080
ENTRYPOINT ["/opt/isac/bin/entrypoint"]
CMD ["help"]
