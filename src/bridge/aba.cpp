#include "bridge.hpp"

#include <pinocchio/algorithm/aba.hpp>

namespace pinid
{
  casadi::Function make_aba(const ADModel & model)
  {
    ADData data(model);
    SX q = SX::sym("q", model.nq), v = SX::sym("v", model.nv), tau = SX::sym("tau", model.nv);
    pinocchio::aba(model, data, to_eigen(q), to_eigen(v), to_eigen(tau));
    return casadi::Function(
      "aba", {q, v, tau}, {to_sx(data.ddq)}, {"q", "v", "tau"}, {"a"}, function_options());
  }
} // namespace pinid
