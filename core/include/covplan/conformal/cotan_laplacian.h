// The P1 finite-element stiffness (cotangent Laplacian) of a planar triangle mesh, in the per-face
// form the conformal map needs: half-cotangent weights per corner, energies, and Dirichlet solves.
//
//   CotanWeights w = ComputeCotanWeights(V, F);
//   double e = DirichletEnergy(w, F, u);          // = integral of |grad u|^2
#ifndef COVPLAN_CONFORMAL_COTAN_LAPLACIAN_H_
#define COVPLAN_CONFORMAL_COTAN_LAPLACIAN_H_

#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace covplan {

// #F x 3: entry (f, k) is half the cotangent of the angle at corner k of face f, the weight of the
// edge opposite that corner (between corners k+1 and k+2).
using CotanWeights = Eigen::Matrix<double, Eigen::Dynamic, 3>;

// V  #V x 2 vertex positions; F  #F x 3 counter-clockwise faces.
CotanWeights ComputeCotanWeights(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F);

// The #V x #V stiffness matrix K with u^T K u = integral of |grad u|^2 (symmetric, PSD).
Eigen::SparseMatrix<double> StiffnessMatrix(const CotanWeights& w, const Eigen::MatrixX3i& F, int num_vertices);

// Integral of |grad u|^2 for the P1 function with vertex values u (#V).
double DirichletEnergy(const CotanWeights& w, const Eigen::MatrixX3i& F, const Eigen::VectorXd& u);

// Right-hand side -K_IB g_B of the Dirichlet problem on the interior vertices (interior_index[v] >=
// 0, n_interior of them), for each column of the boundary data g (#V x c, read at the other
// vertices only).
Eigen::MatrixXd DirichletRhs(const CotanWeights& w, const Eigen::MatrixX3i& F, const std::vector<int>& interior_index,
                             int n_interior, const Eigen::MatrixXd& g);

// Restriction of a #V x #V matrix to the rows and columns where `keep` is true, renumbered in
// vertex order; `index` (#V) gets each kept vertex's new number, -1 for the others.
Eigen::SparseMatrix<double> Restrict(const Eigen::SparseMatrix<double>& K, const std::vector<char>& keep,
                                     std::vector<int>& index);

// P^T K P for the unknowns `index` names: index[v] (#V) is vertex v's unknown in [0, n), or -1 for
// a vertex whose value is given. Several vertices may share an unknown (a floating boundary: the
// vertices of an obstacle held at one value that the solve finds); their rows and columns add up.
// DirichletRhs with the same index gives the matching right-hand side.
Eigen::SparseMatrix<double> Collapse(const Eigen::SparseMatrix<double>& K, const std::vector<int>& index, int n);

}  // namespace covplan

#endif  // COVPLAN_CONFORMAL_COTAN_LAPLACIAN_H_
