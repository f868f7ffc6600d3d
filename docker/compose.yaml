# docker compose -f docker/compose.yaml up --build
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
volumes:
  covplan-data:
