# CDKF-Track image: cdkf-server, the cdkf client, the shipped models and configurations, the
# Cyclone DDS loopback configuration. Build from the repository root (the README's "Docker"
# section says how the server, a client and a CI gate run it):
#
#   docker build -t cdkf-track -f docker/Dockerfile .
#   docker run -d --name cdkf -v cdkf-db:/var/lib/cdkf cdkf-track             # the server
#   docker run --rm --network container:cdkf cdkf-track status                 # a client beside it
#   docker run --rm -v "$PWD/data/sample:/data:ro" -v "$PWD/reports:/reports" cdkf-track \
#     evaluate --det ego=/data/detection/ego --det 1=/data/detection/1 --labels /data/label \
#     --seqmap /data/seqmap.txt --out /reports/sample --require 'samota>=50'
#
# It runs as the user cdkf (uid 1000), who owns the database volume /var/lib/cdkf and /reports.
# The build stage runs the same scripts as the README and CI (scripts/install-deps.sh,
# scripts/build.sh), and copies only what the compile needs before it: a change to the tests,
# benchmarks, fuzz targets, docs or other scripts does not rebuild it (scripts/check-docker.sh).

# ---- build stage: the README's packages and build command ---------------------------------
FROM debian:bookworm AS build
ARG DEBIAN_FRONTEND=noninteractive
# Compile jobs: the builder's cores by default (docker/ci-example/ci.sh passes the runner's).
ARG CDKF_JOBS=
ENV CDKF_NO_TORCH=1 CDKF_DEPS=build
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN ./scripts/install-deps.sh build
COPY CMakeLists.txt ./
COPY cmake cmake
COPY core core
COPY dataset dataset
COPY storage storage
COPY transport transport
COPY protocol protocol
COPY server server
COPY client client
# The Python package (python/) is not built here: pybind11 is not among the build stage's packages.
COPY python python
COPY training training
COPY schema schema
COPY configs configs
COPY models models
COPY scripts/build.sh scripts/build.sh
# The commit the binaries report (`cdkf --version`, runs.software_version): the context has no
# .git (.dockerignore), so without --build-arg CDKF_COMMIT=$(git rev-parse HEAD) it is "unknown".
ARG CDKF_COMMIT=
RUN CDKF_JOBS="${CDKF_JOBS:-$(nproc)}" ./scripts/build.sh \
      -DCDKF_BUILD_TESTS=OFF -DCDKF_BUILD_BENCHMARKS=OFF -DCDKF_BUILD_COMMIT="${CDKF_COMMIT}" \
 && cmake --install build --prefix /opt/cdkf --strip

# ---- runtime stage: the binaries and their shared libraries only --------------------------
FROM debian:bookworm-slim AS runtime
ARG DEBIAN_FRONTEND=noninteractive
COPY scripts/install-deps.sh /tmp/install-deps.sh
RUN /tmp/install-deps.sh runtime && rm -rf /var/lib/apt/lists/* /tmp/install-deps.sh
RUN useradd --uid 1000 --user-group --home-dir /var/lib/cdkf --no-create-home \
      --shell /usr/sbin/nologin cdkf \
 && mkdir -p /var/lib/cdkf /reports /work \
 && chown cdkf:cdkf /var/lib/cdkf /reports /work
COPY --from=build /opt/cdkf /opt/cdkf
COPY docker/entrypoint.sh /usr/local/bin/cdkf-entrypoint
ENV PATH=/opt/cdkf/bin:$PATH \
    CDKF_PREFIX=/opt/cdkf \
    CDKF_DB=/var/lib/cdkf/cdkf.sqlite \
    CDKF_CREDENTIALS=/var/lib/cdkf/credentials
USER cdkf
VOLUME ["/var/lib/cdkf"]
WORKDIR /work
# Healthy while the server answers its status request (a client beside it, on loopback).
HEALTHCHECK --interval=30s --timeout=10s --start-period=15s --retries=3 \
  CMD ["cdkf", "status", "--timeout", "3000"]
ENTRYPOINT ["cdkf-entrypoint"]
CMD ["server"]
