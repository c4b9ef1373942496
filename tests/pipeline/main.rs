//! pipeline integration tests (one binary; modules added per concern).
mod campaign_dag;
mod dag_cache;
mod manifests;
