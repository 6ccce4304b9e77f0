# syntax=docker/dockerfile:1
# The fivebfive nodes: 5-B-5 planner, PyBullet youBot bridge and the demo, on Python 3.11.
#
# Build from the repository root:
#   docker build -f docker/Dockerfile -t fivebfive .
# Behind a TLS-intercepting proxy, hand its CA certificates (one PEM file, any number of certificates)
# to the build as a secret; pip trusts them while it downloads, and they never reach an image layer:
#   docker build --secret id=extra_ca,src=proxy-ca.pem -f docker/Dockerfile -t fivebfive .
# PYTHON_IMAGE selects another python:3.11-slim-bookworm (a mirror, or a local stand-in).
ARG PYTHON_IMAGE=python:3.11-slim-bookworm

FROM ${PYTHON_IMAGE} AS build
ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_ROOT_USER_ACTION=ignore
COPY docker/pip-install.sh /usr/local/bin/pip-install
RUN python -m venv /opt/venv
COPY requirements.txt docker/runtime-packages.txt /src/
# Every version comes from the lock file. No stage has a compiler: a dependency that needs one fails
# the build instead of growing the image (the few sdists pulled in are pure Python).
RUN --mount=type=secret,id=extra_ca \
    pip-install pip==26.3 \
    && pip-install -c /src/requirements.txt -r /src/runtime-packages.txt
COPY ros2_ws/src/fivebfive_planner /src/fivebfive_planner
COPY ros2_ws/src/fivebfive_sim_bridge /src/fivebfive_sim_bridge
RUN --mount=type=secret,id=extra_ca \
    pip-install --no-deps /src/fivebfive_planner /src/fivebfive_sim_bridge \
    && /opt/venv/bin/pip check

FROM ${PYTHON_IMAGE}
LABEL org.opencontainers.image.title="fivebfive" \
      org.opencontainers.image.description="5-B-5 joint trajectory planner and PyBullet youBot bridge (ROS 2 Jazzy, rclpy)" \
      org.opencontainers.image.licenses="Apache-2.0"
# One fixed non-root uid for every container of this image: Fast DDS's shared-memory segments,
# which containers sharing an IPC namespace exchange data through, are opened by that uid.
RUN groupadd --gid 10001 ros \
    && useradd --uid 10001 --gid ros --create-home --home-dir /home/ros --shell /usr/sbin/nologin ros
COPY --from=build /opt/venv /opt/venv
COPY docker/entrypoint.sh /usr/local/bin/fivebfive-entrypoint
# DDS discovery stays on this host by default; see README "Container" for a multi-host setup.
ENV PATH=/opt/venv/bin:$PATH \
    AMENT_PREFIX_PATH=/opt/venv \
    RMW_IMPLEMENTATION=rmw_fastrtps_cpp \
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1
USER 10001:10001
WORKDIR /home/ros
ENTRYPOINT ["fivebfive-entrypoint"]
CMD ["help"]
