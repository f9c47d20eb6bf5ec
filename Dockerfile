# motiontune: API, dashboard and the relayed 3D viewer (/viewer/) on 8000, data in the /data volume.
#   docker build -t motiontune .
#   docker run -p 8000:8000 -e MOTIONTUNE_TOKEN=change-me -v mt-data:/data motiontune
# then open http://localhost:8000/?token=change-me
# The server binds 0.0.0.0 inside the container, so it refuses to start without MOTIONTUNE_TOKEN.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    NUMBA_CACHE_DIR=/tmp/numba-cache \
    MOTIONTUNE_WEB_DIR=/app/web \
    MOTIONTUNE_SAMPLES_DIR=/app/sample_trajectories

WORKDIR /app
COPY . /app
# the same install as the README: pip install the project
RUN pip install . \
 && useradd --create-home --uid 1000 motiontune \
 && mkdir -p /data && chown motiontune /data

USER motiontune
VOLUME ["/data"]
# viser listens on 127.0.0.1:8080 inside the container; the server relays it behind the token
EXPOSE 8000
CMD ["motiontune", "serve", "--host", "0.0.0.0", "--port", "8000", "--viewer-port", "8080", "--data-dir", "/data"]
