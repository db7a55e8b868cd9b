# ferret images, built with the same dependency script as CI and the README.
#   docker build -f docker/Dockerfile -t ferret .              # runtime image: ferretd
#   docker build -f docker/Dockerfile --target build -t ferret-build .
#
# Stage "build" installs the Debian packages with scripts/install-deps.sh, builds the release
# preset and runs the whole test suite. The runtime stage is debian:12-slim with the programs
# and exactly the shared libraries they load (collected with ldd), so that it does not carry
# compilers or headers.
FROM debian:12 AS build
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
RUN ./scripts/test.sh
RUN mkdir -p /opt/ferret/bin /opt/ferret/lib /opt/ferret/scenes \
 && cp build/release/server/ferretd build/release/client/ferret build/release/client/ferret-sim \
       build/release/client/ferret-loadbench /opt/ferret/bin/ \
 && cp scenes/*.yaml /opt/ferret/scenes/ \
 && for b in /opt/ferret/bin/*; do \
      ldd "$b" | awk '/=> \// {print $3}' | xargs -r -I{} cp -L -n {} /opt/ferret/lib/; \
    done \
 && rm -f /opt/ferret/lib/libc.so.* /opt/ferret/lib/libm.so.* /opt/ferret/lib/libpthread.so.* \
          /opt/ferret/lib/libdl.so.* /opt/ferret/lib/librt.so.*

FROM debian:12-slim
COPY --from=build /opt/ferret /opt/ferret
ENV LD_LIBRARY_PATH=/opt/ferret/lib PATH=/opt/ferret/bin:$PATH FERRET_SERVER=127.0.0.1:50051
RUN useradd --system --home /var/lib/ferret --create-home ferret
USER ferret
WORKDIR /var/lib/ferret
VOLUME /var/lib/ferret
EXPOSE 50051 9464
# Inside a container the port must be reachable from outside; give ferretd tokens (and TLS)
# in production, see the README's deployment note.
ENTRYPOINT ["ferretd"]
CMD ["--listen", "0.0.0.0:50051", "--store", "/var/lib/ferret/ferret.db", "--metrics-listen", "0.0.0.0:9464", "--allow-insecure-remote"]
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s CMD ["ferret", "health"]
