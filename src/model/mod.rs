//! The paper's equations (thin lens, S(o), o(S), error models, Pertuz and Hahne models).
