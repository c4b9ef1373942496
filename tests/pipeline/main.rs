//! pipeline integration tests (one binary; modules added per concern).
mod manifests;
mod dag_cache;
mod campaign_dag;
