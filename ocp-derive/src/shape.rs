//! Shapes of values and the struct layouts of `State`, `Input` and `Params`.

use syn::Ident;

use crate::parse::Arg;

/// The shape of an `f64` value: a scalar or a (nested) fixed-size array.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Shape {
    Scalar,
    Array(usize, Box<Shape>),
}

impl Shape {
    /// Number of scalars.
    pub fn size(&self) -> usize {
        match self {
            Shape::Scalar => 1,
            Shape::Array(n, inner) => n * inner.size(),
        }
    }

    /// The Rust type this shape is written as.
    pub fn describe(&self) -> String {
        match self {
            Shape::Scalar => "f64".to_string(),
            Shape::Array(n, inner) => format!("[{}; {n}]", inner.describe()),
        }
    }
}

/// The type of a function argument or return value as far as the macro is concerned.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Kind {
    Shape(Shape),
    Struct(Arg),
    Int,
}

impl Kind {
    pub fn describe(&self) -> String {
        match self {
            Kind::Shape(s) => s.describe(),
            Kind::Struct(a) => a.name().to_string(),
            Kind::Int => "an integer".to_string(),
        }
    }
}

/// One field of an argument struct.
#[derive(Debug, Clone)]
pub struct FieldInfo {
    pub ident: Ident,
    pub shape: Shape,
}

/// The flat layout of `State`, `Input` or `Params`: fields in declaration order, arrays
/// row-major.
#[derive(Debug, Clone)]
pub struct StructInfo {
    pub ident: Ident,
    pub fields: Vec<FieldInfo>,
    pub size: usize,
}

impl StructInfo {
    pub fn field(&self, name: &str) -> Option<(usize, &FieldInfo)> {
        self.fields
            .iter()
            .enumerate()
            .find(|(_, f)| f.ident == name)
    }
}
