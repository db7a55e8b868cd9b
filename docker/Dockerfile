# Builds ferret on Debian 12 with the same dependency script as CI and the README.
#   docker build -f docker/Dockerfile -t ferret .
# The runtime image (ferretd with a health check) is added with the server; today the image
# holds the build and runs the test suite as its check.
FROM debian:12 AS build
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
RUN ./scripts/test.sh
