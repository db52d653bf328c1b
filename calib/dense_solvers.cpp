#include "calib/dense_solvers.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cassert>

namespace lscan::calib {

SymmetricEigen2 symmetricEigen(const Eigen::Matrix2d& A) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(A);
  return {eig.eigenvalues(), eig.eigenvectors()};
}

SymmetricEigen3 symmetricEigen(const Eigen::Matrix3d& A) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(A);
  return {eig.eigenvalues(), eig.eigenvectors()};
}

Svd3 svdOfRows(const Eigen::MatrixXd& A) {
  assert(A.cols() == 3);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinV);
  return {svd.singularValues(), svd.matrixV()};
}

Eigen::Vector3d leastSquares3(const Eigen::MatrixXd& A, const Eigen::VectorXd& b) {
  assert(A.cols() == 3 && A.rows() == b.size());
  return A.jacobiSvd(Eigen::ComputeThinU | Eigen::ComputeThinV).solve(b);
}

}  // namespace lscan::calib
