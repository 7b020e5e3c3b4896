//! Typed byte offsets of plain fields (issue 16): an output that is a plain `f64` field of the
//! model is read by the shell's `fmi2GetReal` as a load at its offset, not through a boxed
//! closure (≈ 20 instructions a value before: the table row, the accessor's kind, the indirect
//! call and the closure's own body; with 119 outputs read at every communication point of a
//! 1 ms run that was ≈ 2.4 k of the ≈ 25 k instructions per served point).
//!
//! A [`FieldPath<M, F>`] says "an `F` lives `offset` bytes into every `M`". It is made only by
//! [`field_path!`](crate::field_path), which takes the offset from `core::mem::offset_of!` (plain
//! fields only: no method, index, deref or enum variant, so the offset holds for every value of
//! `M`; meant for struct fields, not a union's) and the type `F` from the same path written as a field access; and it is composed only
//! by [`FieldPath::then`] and [`FieldPath::each`], which keep that true (a field of a field; the
//! elements of an array at multiples of the element size, the layout Rust guarantees for
//! arrays). The one `unsafe` read rests on that.

use std::marker::PhantomData;

/// An `F` at a fixed byte offset inside every `M` (see the module).
pub struct FieldPath<M, F> {
    offset: usize,
    types: PhantomData<fn(&M) -> &F>,
}

impl<M, F> Clone for FieldPath<M, F> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<M, F> Copy for FieldPath<M, F> {}

impl<M, F> std::fmt::Debug for FieldPath<M, F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "FieldPath(+{})", self.offset)
    }
}

impl<M, F> FieldPath<M, F> {
    /// Made by [`field_path!`](crate::field_path) only.
    ///
    /// # Safety
    /// `offset` is `core::mem::offset_of!(M, path)` of a field path of `M` whose type is `F`
    /// (the macro checks both by writing the path twice).
    #[doc(hidden)]
    pub const unsafe fn from_offset_of(_field: fn(&M) -> &F, offset: usize) -> Self {
        Self {
            offset,
            types: PhantomData,
        }
    }

    /// The byte offset of the field inside `M`.
    pub fn offset(&self) -> usize {
        self.offset
    }

    /// The field `inner` of this field.
    pub fn then<G>(self, inner: FieldPath<F, G>) -> FieldPath<M, G> {
        FieldPath {
            offset: self.offset + inner.offset,
            types: PhantomData,
        }
    }
}

impl<M, E, const N: usize> FieldPath<M, [E; N]> {
    /// The paths of the array's elements (an array's elements lie at multiples of
    /// `size_of::<E>()` from its start).
    pub fn each(self) -> [FieldPath<M, E>; N] {
        std::array::from_fn(|index| FieldPath {
            offset: self.offset + index * std::mem::size_of::<E>(),
            types: PhantomData,
        })
    }
}

impl<M> FieldPath<M, f64> {
    /// The field's value in `model`.
    #[inline]
    pub fn read(&self, model: &M) -> f64 {
        // SAFETY: the invariant of `FieldPath` (made from `offset_of!` of an `f64` field path of
        // `M`, composed by `then`/`each` only).
        unsafe { read_f64_at(model, self.offset) }
    }
}

/// The `f64` `offset` bytes into `model`.
///
/// # Safety
/// An initialized `f64` lies `offset` bytes into every `M`: `offset` is that of a
/// `FieldPath<M, f64>`. (Read unaligned, so that a field of a packed struct is no exception; on
/// x86-64 the load is the same instruction.)
#[inline]
pub(super) unsafe fn read_f64_at<M>(model: &M, offset: usize) -> f64 {
    // SAFETY: the caller's contract; the field lies inside the borrowed `model`.
    unsafe {
        (model as *const M)
            .cast::<u8>()
            .add(offset)
            .cast::<f64>()
            .read_unaligned()
    }
}

/// `field_path!(Model, a.b.c)`: the [`FieldPath`] of the plain field `a.b.c` of `Model` (each
/// step a named field; arrays through [`FieldPath::each`]).
#[macro_export]
macro_rules! field_path {
    ($model:ty, $($field:tt).+) => {{
        // SAFETY: the offset is `offset_of!` of exactly the path whose type the closure names
        // (the same tokens: `offset_of!` refuses anything but fields, so no deref or method
        // slips in through the closure's auto-deref without the macro failing to compile).
        unsafe {
            $crate::fmi2::variables::FieldPath::from_offset_of(
                |model: &$model| &model.$($field).+,
                ::core::mem::offset_of!($model, $($field).+),
            )
        }
    }};
}

#[cfg(test)]
mod tests {
    #[derive(Default)]
    struct Leaf {
        first: f64,
        second: f64,
    }

    #[derive(Default)]
    struct Model {
        flag: bool,
        text: String,
        leaves: [Leaf; 3],
        value: f64,
    }

    #[test]
    fn a_path_reads_the_field_it_names_in_any_instance() {
        let value = field_path!(Model, value);
        let leaves = field_path!(Model, leaves).each();
        let second = field_path!(Leaf, second);
        let mut model = Model {
            flag: true,
            text: "x".to_owned(),
            ..Model::default()
        };
        for (index, leaf) in model.leaves.iter_mut().enumerate() {
            leaf.first = index as f64;
            leaf.second = 10.0 + index as f64;
        }
        model.value = -2.5;
        assert_eq!(value.read(&model), -2.5);
        for (index, leaf) in leaves.iter().enumerate() {
            assert_eq!(leaf.then(second).read(&model), 10.0 + index as f64);
            assert_eq!(
                leaf.then(field_path!(Leaf, first)).read(&model),
                index as f64
            );
        }
        let other = Model::default();
        assert_eq!(leaves[2].then(second).read(&other), 0.0);
        assert!(model.flag && !other.flag && model.text == "x");
    }
}
