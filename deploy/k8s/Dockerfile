# An image for deploy/k8s/montecarlo-job.yaml: the apsis binary (its data files are
# embedded) and the bundled problems. Untested here (see deploy/k8s/README.md).
#   docker build -f deploy/k8s/Dockerfile -t registry.example.org/apsis:0.1.0 .
FROM rust:1.85-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --bin apsis

FROM debian:bookworm-slim
COPY --from=build /src/target/release/apsis /usr/local/bin/apsis
COPY problems /opt/apsis/problems
WORKDIR /results
ENTRYPOINT ["apsis"]
