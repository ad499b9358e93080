# vlmpc + PostgreSQL. From the repository root:
#   VLMPC_TOKEN=$(openssl rand -hex 24) docker compose -f docker/compose.yml up --build
# The migrate service brings the schema to head before the service starts (the service refuses
# a PostgreSQL database that is behind its migrations).
name: vlmpc

x-vlmpc: &vlmpc
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: vlmpc:latest
  environment:
    VLMPC_DATABASE_URL: postgresql+asyncpg://vlmpc:vlmpc@db:5432/vlmpc
    VLMPC_TOKEN: ${VLMPC_TOKEN:?set VLMPC_TOKEN to the API token}
    VLMPC_MODELS__OPENAI_API_KEY: ${OPENAI_API_KEY:-}
    VLMPC_MODELS__ANTHROPIC_API_KEY: ${ANTHROPIC_API_KEY:-}
  volumes:
    - vlmpc-data:/data

services:
  db:
    image: postgres:16-bookworm
    environment:
      POSTGRES_USER: vlmpc
      POSTGRES_PASSWORD: vlmpc
      POSTGRES_DB: vlmpc
    volumes:
      - pg-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U vlmpc -d vlmpc"]
      interval: 5s
      timeout: 3s
      retries: 20

  migrate:
    <<: *vlmpc
    command: ["vlmpc", "db", "upgrade"]
    depends_on:
      db:
        condition: service_healthy
    restart: "no"

  vlmpc:
    <<: *vlmpc
    command: ["vlmpc", "serve"]
    ports:
      - "127.0.0.1:8000:8000"
    # Real-time scheduling for the event loop (server.loop_rt_priority, 5) and the Go1 link
    # (go1.link_rt_priority, 10) where the host grants it: a stop is read at once under load.
    ulimits:
      rtprio: 20
    depends_on:
      migrate:
        condition: service_completed_successfully
    restart: unless-stopped

volumes:
  vlmpc-data:
  pg-data:
