#include "bridge.hpp"

#include <pinocchio/algorithm/crba.hpp>

namespace pinid
{
  casadi::Function make_crba(const ADModel & model)
  {
    ADData data(model);
    SX q = SX::sym("q", model.nq);
    pinocchio::crba(model, data, to_eigen(q));
    // crba fills the upper triangle only.
    data.M.triangularView<Eigen::StrictlyLower>() =
      data.M.transpose().triangularView<Eigen::StrictlyLower>();
    return casadi::Function("crba", {q}, {to_sx(data.M)}, {"q"}, {"M"}, function_options());
  }
} // namespace pinid
