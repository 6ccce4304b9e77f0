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
# Every version comes from the lock file. This stage has no compiler: a dependency that needs one
# fails the build instead of growing the image (the few sdists pulled in are pure Python).
RUN --mount=type=secret,id=extra_ca \
    pip-install pip==26.3 \
    && pip-install -c /src/requirements.txt -r /src/runtime-packages.txt
COPY ros2_ws/src/fivebfive_planner /src/fivebfive_planner
COPY ros2_ws/src/fivebfive_sim_bridge /src/fivebfive_sim_bridge
RUN --mount=type=secret,id=extra_ca \
    pip-install --no-deps /src/fivebfive_planner /src/fivebfive_sim_bridge \
    && /opt/venv/bin/pip check

# tf2_msgs (PyPI has no wheel of it) is built in a stage of its own, the only one with a compiler,
# cmake, Python's headers (Debian's, for a base without them: the stand-in) and the rosidl
# toolchain; its installed files alone, staged under /stage, reach the image.
FROM build AS interfaces
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends cmake g++ make libpython3-dev \
    && rm -rf /var/lib/apt/lists/*
COPY interfaces /src/interfaces
RUN --mount=type=secret,id=extra_ca \
    pip-install -c /src/requirements.txt -r /src/interfaces/build-requirements.txt
COPY scripts/build-interfaces /src/scripts/build-interfaces
RUN DESTDIR=/stage /src/scripts/build-interfaces /opt/venv

FROM ${PYTHON_IMAGE}
LABEL org.opencontainers.image.title="fivebfive" \
      org.opencontainers.image.description="5-B-5 joint trajectory planner and PyBullet youBot bridge (ROS 2 Jazzy, rclpy)" \
      org.opencontainers.image.licenses="Apache-2.0"
# One fixed non-root uid for every container of this image: Fast DDS's shared-memory segments,
# which containers sharing an IPC namespace exchange data through, are opened by that uid.
RUN groupadd --gid 10001 ros \
    && useradd --uid 10001 --gid ros --create-home --home-dir /home/ros --shell /usr/sbin/nologin ros
COPY --from=build /opt/venv /opt/venv
COPY --from=interfaces /stage/opt/venv /opt/venv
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
