# CDKF-Track image: cdkf-server, the cdkf client, the shipped models and configurations, the
# Cyclone DDS loopback configuration. Build from the repository root:
#
#   docker build -t cdkf-track -f docker/Dockerfile .
#   docker run --rm -v "$PWD/data/sample:/data:ro" cdkf-track eval --labels /data/label ...
#
# The build stage runs the same scripts as the README and CI (scripts/install-deps.sh,
# scripts/build.sh); scripts/check-docker.sh checks this file statically in CI.

# ---- build stage: the README's packages and build command ---------------------------------
FROM debian:bookworm AS build
ENV DEBIAN_FRONTEND=noninteractive CDKF_NO_TORCH=1 CDKF_DEPS=build
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN ./scripts/install-deps.sh build
COPY CMakeLists.txt ./
COPY core core
COPY dataset dataset
COPY storage storage
COPY transport transport
COPY protocol protocol
COPY server server
COPY client client
COPY support support
COPY training training
COPY benchmarks benchmarks
COPY tests tests
COPY fuzz fuzz
COPY schema schema
COPY configs configs
COPY models models
COPY data/sample data/sample
COPY scripts scripts
RUN ./scripts/build.sh -DCDKF_BUILD_TESTS=OFF -DCDKF_BUILD_BENCHMARKS=OFF \
 && cmake --install build --prefix /opt/cdkf

# ---- runtime stage: the binaries and their shared libraries only --------------------------
FROM debian:bookworm-slim AS runtime
ENV DEBIAN_FRONTEND=noninteractive
COPY scripts/install-deps.sh /tmp/install-deps.sh
RUN /tmp/install-deps.sh runtime && rm -rf /var/lib/apt/lists/* /tmp/install-deps.sh
COPY --from=build /opt/cdkf /opt/cdkf
COPY docker/entrypoint.sh /usr/local/bin/cdkf-entrypoint
ENV PATH=/opt/cdkf/bin:$PATH \
    CYCLONEDDS_URI=file:///opt/cdkf/share/cdkf/cyclonedds-loopback.xml \
    CDKF_PREFIX=/opt/cdkf \
    CDKF_DB=/var/lib/cdkf/cdkf.sqlite
RUN mkdir -p /var/lib/cdkf /reports
VOLUME ["/var/lib/cdkf"]
WORKDIR /work
ENTRYPOINT ["cdkf-entrypoint"]
CMD ["server"]
