#!/bin/sh
# Build stage only: `pip install ARGS` into /opt/venv, trusting the system's CA certificates plus the
# optional `extra_ca` build secret (a TLS-intercepting proxy's). The combined bundle lives for this
# call only, so no layer keeps a certificate.
set -eu
bundle=$(mktemp)
trap 'rm -f "$bundle"' EXIT
cat /etc/ssl/certs/ca-certificates.crt >"$bundle"
if [ -s /run/secrets/extra_ca ]; then
  cat /run/secrets/extra_ca >>"$bundle"
fi
/opt/venv/bin/pip install --cert "$bundle" "$@"
