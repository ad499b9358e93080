# vlmpc service image: the API, dashboard and MuJoCo sim (CPU rendering through EGL/Mesa).
# Build from the repository root:  docker build -f docker/Dockerfile -t vlmpc .
# (`make docker-check` builds and runs it here without a registry: docs/deployment.md.)
FROM python:3.11-slim-bookworm

# EGL + Mesa for offscreen MuJoCo rendering, OSMesa as the fallback, libusb for RealSense.
RUN apt-get -o Acquire::Retries=3 update \
 && apt-get -o Acquire::Retries=3 install -y --no-install-recommends \
      libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 libusb-1.0-0 \
 && rm -rf /var/lib/apt/lists/*

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    MUJOCO_GL=egl \
    MESA_SHADER_CACHE_DIR=/data/mesa-shader-cache \
    VLMPC_DATA_DIR=/data \
    VLMPC_SERVER__HOST=0.0.0.0 \
    VLMPC_SERVER__PORT=8000

WORKDIR /app
COPY pyproject.toml constraints.txt README.md alembic.ini ./
COPY vlmpc_types ./vlmpc_types
COPY planner ./planner
COPY robot_driver ./robot_driver
COPY server ./server
COPY migrations ./migrations
COPY web ./web
# Editable install: the service finds web/ and migrations/ beside its packages in /app; every
# package at the version constraints.txt pins, as `make run` installs them.
RUN pip install -c constraints.txt -e ".[realsense]"

RUN useradd --create-home --uid 10001 vlmpc \
 && mkdir -p /data \
 && chown vlmpc:vlmpc /data
USER vlmpc
VOLUME ["/data"]
EXPOSE 8000

# The port the service was given (VLMPC_SERVER__PORT), not always 8000.
HEALTHCHECK --interval=15s --timeout=3s --start-period=20s --retries=3 \
  CMD ["python", "-c", "import os, sys, urllib.request; port = os.environ.get('VLMPC_SERVER__PORT', '8000'); sys.exit(0 if urllib.request.urlopen(f'http://127.0.0.1:{port}/healthz', timeout=2).status == 200 else 1)"]

CMD ["vlmpc", "serve"]
