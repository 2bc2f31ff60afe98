//! Where results go, treated like a database's files: safe replacement of
//! a file (`atomic`), the one chunk loop (`chunk_compute`) pushing rows
//! into a sink (`sink`: the chunked durable run, `chunked`, is one) over a
//! source made a chunk at a time (`source`), the results CSV and the one
//! reader of either results file (`results`), results.parquet
//! (`columnar`), the folder lock (`lock`),
//! shards (`shard`) and their merge (`merge`).

pub mod atomic;
pub(crate) mod chunk_compute;
pub mod chunked;
pub mod columnar;
pub mod fault;
pub mod finished;
pub mod folder;
pub mod lock;
pub mod manifest;
pub(crate) mod mark;
pub mod merge;
pub(crate) mod merge_record;
pub mod outdir;
pub mod owned;
pub(crate) mod progress;
pub mod record;
pub mod results;
pub mod shard;
pub(crate) mod sink;
pub mod sizing;
pub mod source;
pub(crate) mod step_record;
