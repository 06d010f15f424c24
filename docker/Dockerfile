# SPDX-License-Identifier: MIT
# hil-bridge as an image: `hil run`, `hil serve` and `hil campaign` in a slim Debian 12 with only
# the runtime libraries (docs/docker.md). Two stages:
#   build    Debian 12 with the build dependencies (scripts/setup.sh --build), the project built
#            and its runtime files laid out under /stage (docker/stage-runtime.sh)
#   runtime  debian:12-slim, the shared libraries hil links (the hil-bridge package's Depends),
#            /stage copied in, a non-root user, /runs a volume for run directories
#   docker build -f docker/Dockerfile -t hil-bridge .
#   docker run --rm -v hil-runs:/runs hil-bridge                 # the default rig, verdict last
#   docker compose -f docker/compose.yaml up                     # emulator + remote controller
FROM debian:12 AS build
ENV DEBIAN_FRONTEND=noninteractive
COPY . /src
WORKDIR /src
RUN scripts/setup.sh --build \
    && cmake -S . -B /build -DCMAKE_BUILD_TYPE=Release -DHIL_BENCH=OFF \
    && cmake --build /build -j"$(nproc)" \
    && docker/stage-runtime.sh /build /stage

FROM debian:12-slim AS runtime
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
    && apt-get install -y --no-install-recommends libfmt9 libspdlog1.10 libssl3 libtomlplusplus3 zlib1g libcomedi0 \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /stage/ /
RUN useradd --system --create-home --uid 10001 --shell /usr/sbin/nologin hil \
    && mkdir -p /runs \
    && chown hil:hil /runs
USER hil
WORKDIR /runs
VOLUME ["/runs"]
# hil serve --listen tcp:0.0.0.0:5025; the live view (--live 0.0.0.0:8765)
EXPOSE 5025 8765
ENTRYPOINT ["/usr/local/bin/hil-entrypoint"]
CMD ["run", "balance_robot"]
