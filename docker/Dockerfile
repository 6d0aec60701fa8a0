# The isac-twin image: one image for the twin (isac-twin), the UAV agents (isac-agent) and the
# CLI (isac), chosen by the command (docker/entrypoint). Multi-stage: the builder installs the
# build packages through scripts/setup --build-only (so image and README cannot drift) and
# builds with scripts/build (Release, no tests or benchmarks); the runtime stage installs no
# packages: it holds the shared libraries the programs load (their ldd closure, staged by
# docker/stage-runtime, less what the base image has in the same bytes), Fast DDS's
# fast-discovery-server, the programs, config/, models/ and the dashboard bundle, and runs as
# the non-root user `isac`. docs/deploy.md, "Containers".
#
#   docker build -f docker/Dockerfile -t isac-twin .        (a registry gives debian:bookworm)
#   podman --runtime runc build -f docker/Dockerfile --build-arg BASE_IMAGE=localhost/bookworm-base \
#     -t localhost/isac-twin .                              (no registry: scripts/test-containers)
#
# BASE_IMAGE: a Debian bookworm image, by default the public debian:bookworm; where no registry
# is reachable, scripts/test-containers debootstraps localhost/bookworm-base and passes it.
# BUILD_JOBS: compile jobs.
ARG BASE_IMAGE=debian:bookworm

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
    && ISAC_BUILD_JOBS=${BUILD_JOBS} scripts/build -DISAC_BUILD_TESTS=OFF -DISAC_BUILD_BENCH=OFF -DISAC_WITH_PYTHON=OFF
COPY docker/stage-runtime docker/entrypoint /src/docker/
RUN docker/stage-runtime /stage

FROM ${BASE_IMAGE} AS runtime
COPY --from=builder /stage/opt/isac /opt/isac
# One layer: the staged libraries the base image lacks go to /opt/isac/lib, searched first by
# the loader (docker/stage-runtime --install checks that every program loads the staged bytes);
# the user isac. The programs run in /opt/isac, so config/paper.json and models/paper.pt read
# as in a checkout; runs/ (the twin's store, runs/twin by default) is the one folder isac writes.
RUN --mount=type=bind,from=builder,source=/stage,target=/stage \
    /stage/stage-runtime --install /stage \
    && useradd --create-home --home-dir /home/isac --uid 10001 --shell /usr/sbin/nologin isac \
    && chown isac:isac /opt/isac/runs
ENV PATH=/opt/isac/bin:$PATH \
    ISAC_CONFIG_DIR=/opt/isac/config \
    ISAC_DDS_TRANSPORT=udp
USER isac
WORKDIR /opt/isac
EXPOSE 8080
ENTRYPOINT ["/opt/isac/bin/entrypoint"]
CMD ["help"]
