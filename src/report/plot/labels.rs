//! Axis labels of the indices and config keys: the model's own (the index
//! table of `model::indices`, the key table of `model::keys`), not a copy.

pub(crate) use crate::model::indices::index_label;
pub(crate) use crate::model::keys::key_label;
