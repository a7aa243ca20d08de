# floodsph: the job service (`floodsph serve`) in a slim image.
# Build:  docker build -t floodsph .
# Run:    docker run -p 8080:8080 -v floodsph-data:/data floodsph
#
# The build needs no database: queries are checked at run time and the migrations are embedded
# in the binary (sqlx::migrate!); SQLite is compiled in (bundled), so the runtime image needs no
# system SQLite either.

FROM rust:1-slim-bookworm AS build
WORKDIR /src
# Dependencies first, so that a source change does not rebuild them: a skeleton of every
# workspace member with the real manifests and lock file.
COPY Cargo.toml Cargo.lock ./
COPY crates/scenario/Cargo.toml crates/scenario/
COPY crates/results/Cargo.toml crates/results/
COPY crates/sph/Cargo.toml crates/sph/
COPY crates/store/Cargo.toml crates/store/
COPY crates/server/Cargo.toml crates/server/
RUN for c in scenario results sph store server; do \
        mkdir -p crates/$c/src && echo "" > crates/$c/src/lib.rs; \
    done \
    && mkdir -p src && echo "fn main() {}" > src/main.rs \
    && cargo fetch --locked \
    && cargo build --release --locked --offline \
    && rm -rf src crates/*/src
# The real sources (only what the binary needs).
COPY src src
COPY crates crates
COPY migrations migrations
# Touch so cargo sees the sources as newer than the skeleton's artefacts.
RUN find src crates -name '*.rs' -exec touch {} + \
    && cargo build --release --locked --offline --bin floodsph \
    && cp target/release/floodsph /usr/local/bin/floodsph

FROM debian:bookworm-slim AS runtime
RUN useradd --system --uid 10001 --home-dir /data floodsph \
    && mkdir -p /data && chown floodsph /data
COPY --from=build /usr/local/bin/floodsph /usr/local/bin/floodsph
USER floodsph
# The database lives on the volume; it is created with its schema on first start.
VOLUME ["/data"]
ENV FLOODSPH_ADDR=0.0.0.0:8080 \
    FLOODSPH_DATABASE=/data/floodsph.db \
    RUST_LOG=info
EXPOSE 8080
STOPSIGNAL SIGTERM
# SIGTERM (docker stop) gives running jobs back to the queue; allow it time with --stop-timeout.
ENTRYPOINT ["floodsph"]
CMD ["serve"]
