# docker compose -f docker/compose.yaml up --build
#   one server on the embedded store, gRPC on 50051 and REST on 8080.
# docker compose -f docker/compose.yaml --profile replicas up --build postgres redis covplan-1 covplan-2 covplan-3
#   three replicas on one PostgreSQL and one Redis: any of them serves any session (REST on 8081,
#   8082 and 8083, gRPC on 50061, 50062 and 50063); kill one and its sessions go on on another.
x-replica: &replica
  build:
    context: ..
    dockerfile: docker/Dockerfile
  profiles: [replicas]
  environment:
    COVPLAN_LOG_LEVEL: info
    COVPLAN_CACHE_MB: "1024"
    COVPLAN_STORE: postgresql://covplan:covplan@postgres:5432/covplan
    COVPLAN_REDIS: redis:6379
  depends_on:
    postgres: {condition: service_healthy}
    redis: {condition: service_started}
  stop_grace_period: 10s
  restart: unless-stopped

services:
  covplan:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "50051:50051"
      - "8080:8080"
    environment:
      COVPLAN_LOG_LEVEL: info
      COVPLAN_CACHE_MB: "1024"
    volumes:
      - covplan-data:/var/lib/covplan
    stop_grace_period: 10s
    restart: unless-stopped

  postgres:
    image: postgres:15
    profiles: [replicas]
    environment:
      POSTGRES_USER: covplan
      POSTGRES_PASSWORD: covplan
      POSTGRES_DB: covplan
    volumes:
      - covplan-postgres:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "covplan"]
      interval: 2s
      retries: 30
  redis:
    image: redis:7
    profiles: [replicas]
    command: ["redis-server", "--save", "", "--appendonly", "no"]
  covplan-1:
    <<: *replica
    ports: ["50061:50051", "8081:8080"]
  covplan-2:
    <<: *replica
    ports: ["50062:50051", "8082:8080"]
  covplan-3:
    <<: *replica
    ports: ["50063:50051", "8083:8080"]
volumes:
  covplan-data:
  covplan-postgres:
