//! A component of the wrong world (`sds-test:other/other`), which the host must refuse at load.
#![cfg_attr(
    target_arch = "wasm32",
    expect(unsafe_code, reason = "wit-bindgen's generated export glue, expanded in this crate")
)]

#[cfg(target_arch = "wasm32")]
mod bindings {
    //! Bindings for the `other` world.
    #![allow(missing_docs, reason = "generated code")]
    wit_bindgen::generate!({ path: "wit", world: "other" });
}

/// Reverses its input; the only export of the `other` world.
pub fn run(input: &str) -> String {
    input.chars().rev().collect()
}

#[cfg(target_arch = "wasm32")]
struct Other;

#[cfg(target_arch = "wasm32")]
impl bindings::Guest for Other {
    fn run(input: String) -> String {
        run(&input)
    }
}

#[cfg(target_arch = "wasm32")]
bindings::export!(Other with_types_in bindings);
