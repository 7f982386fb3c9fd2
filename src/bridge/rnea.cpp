#include "bridge.hpp"

#include <pinocchio/algorithm/rnea.hpp>

namespace pinid
{
  casadi::Function make_rnea(const ADModel & model)
  {
    ADData data(model);
    SX q = SX::sym("q", model.nq), v = SX::sym("v", model.nv), a = SX::sym("a", model.nv);
    pinocchio::rnea(model, data, to_eigen(q), to_eigen(v), to_eigen(a));
    return casadi::Function(
      "rnea", {q, v, a}, {to_sx(data.tau)}, {"q", "v", "a"}, {"tau"}, function_options());
  }
} // namespace pinid
