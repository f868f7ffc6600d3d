# Multi-stage image built from the same scripts CI runs. Build: docker build -f docker/Dockerfile .
FROM debian:bookworm AS build
WORKDIR /src
COPY . .
RUN bash scripts/install-deps.sh && bash scripts/build.sh

FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends libcholmod3 libgmpxx4ldbl libmpfr6 libabsl20220623 \
      libopenblas0-pthread \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home /var/lib/covplan covplan
COPY --from=build /src/build/client/covplan /usr/local/bin/covplan
COPY examples /opt/covplan/examples
USER covplan
ENTRYPOINT ["covplan"]
CMD ["map", "/opt/covplan/examples/yard.geojson"]
