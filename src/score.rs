//! The objectness scorer interface.
