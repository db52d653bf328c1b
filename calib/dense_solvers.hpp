#pragma once
// Small dense decompositions the calibration math needs, compiled once for the whole project:
// Eigen's SelfAdjointEigenSolver and JacobiSVD cost several seconds of compile time in every
// file that instantiates them (measured: 7 s for a 2 x 2 eigen-solver, 9 s for a dynamic SVD), so
// the files that need them call these instead. The results are Eigen's, unchanged.
#include <Eigen/Core>

namespace lscan::calib {

/// Eigen-decomposition of a symmetric matrix: eigenvalues ascending, unit eigenvectors as the
/// columns in the same order.
struct SymmetricEigen2 {
  Eigen::Vector2d values;
  Eigen::Matrix2d vectors;
};
struct SymmetricEigen3 {
  Eigen::Vector3d values;
  Eigen::Matrix3d vectors;
};
SymmetricEigen2 symmetricEigen(const Eigen::Matrix2d& A);
SymmetricEigen3 symmetricEigen(const Eigen::Matrix3d& A);

/// Singular value decomposition of an n x 3 matrix (Jacobi): singular values descending, right
/// singular vectors as the columns in the same order.
struct Svd3 {
  Eigen::Vector3d singular_values;
  Eigen::Matrix3d V;
};
Svd3 svdOfRows(const Eigen::MatrixXd& A);  ///< A.cols() == 3

/// The minimum-norm least-squares solution of A x = b for an n x 3 matrix A, by SVD.
Eigen::Vector3d leastSquares3(const Eigen::MatrixXd& A, const Eigen::VectorXd& b);

}  // namespace lscan::calib
