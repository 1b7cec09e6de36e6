//! Structs the host shares with `shaders/vehicle.wgsl`, each written out once in Rust:
//! [`wgsl_struct!`] declares the struct and makes its f32 instance (the GPU's) a bytemuck
//! `Pod` with its [`StructLayout`], which a test compares with the WGSL twin as naga lays it out.

/// One struct's layout: WGSL name, size and `(member, offset, size)` in bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StructLayout {
    pub name: &'static str,
    pub size: usize,
    pub members: Vec<(&'static str, usize, usize)>,
}

/// A struct with a WGSL twin of the same name and members.
pub trait WgslStruct: bytemuck::Pod {
    fn layout() -> StructLayout;
}

/// Declares a `#[repr(C)]` struct whose every field is `pub`; a struct generic over its float
/// type (`Name<T>`) is shared as `Name<f32>`. The shared instance is `Pod` (every field `Pod`,
/// no padding, both checked at compile time) and implements [`WgslStruct`].
macro_rules! wgsl_struct {
    (
        $(#[$meta:meta])*
        pub struct $name:ident $(<$t:ident>)? {
            $($(#[$field_meta:meta])* pub $field:ident : $fty:ty),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[repr(C)]
        pub struct $name $(<$t>)? {
            $($(#[$field_meta])* pub $field: $fty),*
        }

        const _: () = {
            $(type $t = f32;)?
            type Host = $name $(<$t>)?;

            fn _every_field_is_pod() {
                fn pod<X: bytemuck::Pod>() {}
                $(pod::<$fty>();)*
            }
            assert!(
                ::std::mem::size_of::<Host>() == 0 $(+ ::std::mem::size_of::<$fty>())*,
                "a struct shared with WGSL has padding: make it an explicit field"
            );
            // SAFETY: repr(C), every field Pod and no padding (both checked above).
            unsafe impl bytemuck::Zeroable for Host {}
            unsafe impl bytemuck::Pod for Host {}

            impl $crate::sim::wgsl::WgslStruct for Host {
                fn layout() -> $crate::sim::wgsl::StructLayout {
                    $crate::sim::wgsl::StructLayout {
                        name: stringify!($name),
                        size: ::std::mem::size_of::<Host>(),
                        members: vec![$((
                            stringify!($field),
                            ::std::mem::offset_of!(Host, $field),
                            ::std::mem::size_of::<$fty>(),
                        )),*],
                    }
                }
            }
        };
    };
}

pub(crate) use wgsl_struct;
