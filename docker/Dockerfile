# covplan-server image, built from the same scripts CI runs (scripts/install-deps.sh, scripts/build.sh).
#   docker build -f docker/Dockerfile -t covplan .
#   docker run -p 50051:50051 -p 8080:8080 -v covplan-data:/var/lib/covplan covplan
FROM debian:bookworm AS build
WORKDIR /src
COPY . .
RUN bash scripts/install-deps.sh --build-only && bash scripts/build.sh

FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends libcholmod3 libgmpxx4ldbl libmpfr6 libabsl20220623 \
      libopenblas0-pthread libgrpc++1.51 libprotobuf32 libspdlog1.10 libsqlite3-0 libpq5 libhiredis0.14 libcpp-httplib0.11 \
      librsvg2-2 libcairo2 libproj25 proj-data \
      curl ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /var/lib/covplan covplan \
 && mkdir -p /var/lib/covplan && chown covplan /var/lib/covplan
COPY --from=build /src/build/server/covplan-server /usr/local/bin/covplan-server
COPY --from=build /src/build/client/covplan /usr/local/bin/covplan
COPY examples /opt/covplan/examples
# The image listens on every address. Without API keys that needs COVPLAN_INSECURE (a container on
# a private network); mount a keys file and set COVPLAN_API_KEYS=/path/to/keys (and
# COVPLAN_INSECURE=false) to require keys, as docker/kubernetes.yaml does.
ENV COVPLAN_HOST=0.0.0.0 \
    COVPLAN_INSECURE=true \
    COVPLAN_GRPC_PORT=50051 \
    COVPLAN_HTTP_PORT=8080 \
    COVPLAN_DATA_DIR=/var/lib/covplan \
    COVPLAN_LOAD_REGION=/opt/covplan/examples/yard.geojson
VOLUME ["/var/lib/covplan"]
EXPOSE 50051 8080
USER covplan
HEALTHCHECK --interval=10s --timeout=3s --start-period=20s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
STOPSIGNAL SIGTERM
ENTRYPOINT ["covplan-server"]
