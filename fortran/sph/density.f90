!> density: SPH density and smoothing length solved together, with the grad-h factor
!! and the velocity divergence and curl used by the viscosity switch.
!!
!! For each active particle a, h_a is the root of
!!   F(h) = sum_b m_b W(|r_ab|, h) - m_a (eta/h)^3 = 0       (h = eta (m_a/rho_a)^(1/3))
!! found by Newton-Raphson, dF/dh = sum_b m_b dW/dh + 3 m_a eta^3 / h^4, stopped when the
!! relative change of h is below tol (the last step being quadratic, the relation then
!! holds to far better than tol). The final sums at the converged h give
!!   rho_a   = sum_b m_b W_ab(h_a)                           (self term included)
!!   Omega_a = 1 - dh/drho sum_b m_b dW_ab/dh = 1 + h_a/(3 rho_a) sum_b m_b dW_ab(h_a)/dh
!!   div v_a = -1/(Omega_a rho_a) sum_b m_b v_ab . grad_a W_ab(h_a)
!!   |curl v_a| = |1/(Omega_a rho_a) sum_b m_b v_ab x grad_a W_ab(h_a)|
!!   zeta_a  = dh/drho sum_{b /= a} m_b dphi_ab(h_a)/dh = -h_a/(3 rho_a) sum_{b /= a} m_b dphi/dh
!! (zeta: the softening-length gradient term of self-gravity, Price & Monaghan 2007, eq. 26;
!! hydro_forces turns it into the matching correction to the gravitational acceleration)
!! (Price 2012, JCP 231, 759, eqs. 10-13, 101-103; Springel & Hernquist 2002, MNRAS 333, 649).
!!
!! Neighbours come from the tree in groups (tree.f90 tree_walk): for each leaf, the leaves
!! within the largest search radius of its particles are gathered once, and every
!! particle filters them to its own list (tree_nodes_near). If h grows beyond the radius
!! searched, that particle is searched again by a point walk.
!! The tree's hmax values are updated with the result, ready for hydro_forces. All
!! particle arrays are in tree order (tree.f90).
module density
   use kinds, only: dp, sp, flag_kind
   use kernel, only: kernel_radius, kernel_norm, kernel_f_df, soft_dphidh
   use tree, only: tree_t, tree_nodes_t, tree_update_h, tree_walk, tree_nodes_near, tree_size, tree_leaf_count, &
                   tree_leaf_info
   implicit none
   private

   real(dp), parameter, public :: density_tol_default = 1.0e-4_dp
   !> Newton-Raphson iterations before a particle is reported as unconverged
   integer, parameter :: max_iterations = 60
   !> first search radius in units of kernel_radius * h (room for h to grow)
   real(dp), parameter :: search_factor = 1.1_dp
   !> largest factor by which one Newton step may change h
   real(dp), parameter :: max_step_factor = 2.0_dp
   integer, parameter :: initial_capacity = 256

   integer, parameter, public :: density_err_input = 1     !< n or eta invalid
   integer, parameter, public :: density_err_unconverged = 2

   public :: density_solve, grow_neighbour_buffer

contains

   !> Solve for h and rho of the active particles (tree order throughout).
   !! t      tree built (tree_build) over the current positions and masses
   !! pos, mass (3,n), (n) positions and masses
   !! vel    (3,n) velocities, for div v and curl v
   !! active (n) which particles to solve; the others are left untouched
   !! eta    h = eta (m/rho)^(1/3); tol relative tolerance on h
   !! h      (n) in: guess (<= 0: estimated from the tree); out: solution
   !! rho, omega, divv, curlv, zeta (n) out for active particles (curlv = |curl v|);
   !!        omega, divv, curlv and zeta are computed in double precision and stored in
   !!        single (kinds.f90 sp)
   !! ierr   0; density_err_input; density_err_unconverged (nfail particles kept their
   !!        last iterate)
   subroutine density_solve(t, n, pos, mass, vel, active, eta, tol, h, rho, omega, divv, curlv, zeta, &
                            ierr, nfail)
      type(tree_t), intent(inout) :: t
      integer, intent(in) :: n
      real(dp), intent(in) :: pos(3, n), mass(n), vel(3, n), eta, tol
      logical(flag_kind), intent(in) :: active(n)
      real(dp), intent(inout) :: h(n)
      real(dp), intent(inout) :: rho(n)
      real(sp), intent(inout) :: omega(n), divv(n), curlv(n), zeta(n)
      integer, intent(out) :: ierr, nfail
      type(tree_nodes_t) :: leaves, point
      integer, allocatable :: nbk(:), sub(:)
      real(dp), allocatable :: nbr(:)
      integer :: il, nf
      ierr = 0
      nfail = 0
      if (n /= tree_size(t) .or. n < 1 .or. .not. (eta > 0.0_dp) .or. .not. (tol > 0.0_dp)) then
         ierr = density_err_input
         return
      end if
      nf = 0
      !$omp parallel private(leaves, point, nbk, nbr, sub) reduction(+:nf)
      allocate (nbk(initial_capacity), nbr(initial_capacity))
      !$omp do schedule(dynamic, 4)
      do il = 1, tree_leaf_count(t)
         call density_leaf(t, il, n, pos, mass, vel, active, eta, tol, h, rho, omega, &
                           divv, curlv, zeta, leaves, point, sub, nbk, nbr, nf)
      end do
      !$omp end do
      deallocate (nbk, nbr)
      !$omp end parallel
      nfail = nf
      if (nfail > 0) ierr = density_err_unconverged
      call tree_update_h(t, n, h)
   end subroutine density_solve

   !> the density solve of the active particles of leaf il
   subroutine density_leaf(t, il, n, pos, mass, vel, active, eta, tol, h, rho, omega, divv, curlv, &
                           zeta, leaves, point, sub, nbk, nbr, nfail)
      type(tree_t), intent(in) :: t
      integer, intent(in) :: il, n
      real(dp), intent(in) :: pos(3, n), mass(n), vel(3, n), eta, tol
      logical(flag_kind), intent(in) :: active(n)
      real(dp), intent(inout) :: h(n), rho(n)
      real(sp), intent(inout) :: omega(n), divv(n), curlv(n), zeta(n)
      type(tree_nodes_t), intent(inout) :: leaves, point
      integer, allocatable, intent(inout) :: sub(:), nbk(:)
      real(dp), allocatable, intent(inout) :: nbr(:)
      integer, intent(inout) :: nfail
      integer :: a, nnb, iter, first, last
      real(dp) :: h0, radius, ha, rs, hnew, rhos, drhodh, rhoh, f, df, xa(3), lo(3), hi(3), hmax
      real(dp) :: omega_a, divv_a, curlv_a, zeta_a
      logical :: any_active, converged

      call tree_leaf_info(t, il, first, last, lo, hi, hmax)
      any_active = any(active(first:last))
      if (.not. any_active) return

      h0 = leaf_h_guess(lo, hi, last - first + 1, eta)
      radius = 0.0_dp
      do a = first, last
         if (.not. active(a)) cycle
         if (.not. (h(a) > 0.0_dp)) h(a) = h0
         radius = max(radius, kernel_radius*search_factor*h(a))
      end do
      call tree_walk(t, lo, hi, radius, .false., leaves)

      do a = first, last
         if (.not. active(a)) cycle
         xa = pos(:, a)
         ha = h(a)
         rs = kernel_radius*search_factor*ha
         call filter_leaves(leaves, pos, xa, rs, sub, nbk, nbr, nnb)
         converged = .false.
         do iter = 1, max_iterations
            call sums(mass, nbk, nbr, nnb, ha, rhos, drhodh)
            rhoh = mass(a)*(eta/ha)**3
            f = rhos - rhoh
            df = drhodh + 3.0_dp*rhoh/ha
            if (df > 0.0_dp) then
               hnew = ha - f/df
            else
               hnew = eta*(mass(a)/rhos)**(1.0_dp/3.0_dp)
            end if
            hnew = min(max(hnew, ha/max_step_factor), ha*max_step_factor)
            converged = abs(hnew - ha) < tol*ha
            ha = hnew
            if (kernel_radius*ha >= rs) then
               rs = kernel_radius*search_factor*ha
               call tree_walk(t, xa, xa, rs, .false., point)
               call filter_leaves(point, pos, xa, rs, sub, nbk, nbr, nnb)
            end if
            if (converged) exit
         end do
         if (.not. converged) nfail = nfail + 1
         h(a) = ha
         call final_sums(n, a, pos, mass, vel, nbk, nbr, nnb, ha, rho(a), omega_a, divv_a, curlv_a, zeta_a)
         omega(a) = real(omega_a, sp)
         divv(a) = real(divv_a, sp)
         curlv(a) = real(curlv_a, sp)
         zeta(a) = real(zeta_a, sp)
      end do
   end subroutine density_leaf

   !> h guess from the leaf's box: eta times the mean spacing, the box padded by one
   !! spacing so that flat or linear leaves (lattices) do not give zero volume
   pure function leaf_h_guess(lo, hi, count, eta) result(h0)
      real(dp), intent(in) :: lo(3), hi(3), eta
      integer, intent(in) :: count
      real(dp) :: h0, side(3), pad, c
      c = real(count, dp)
      side = hi - lo
      pad = maxval(side)/c**(1.0_dp/3.0_dp)
      if (pad <= 0.0_dp) pad = 1.0_dp
      side = side + pad
      h0 = eta*(side(1)*side(2)*side(3)/c)**(1.0_dp/3.0_dp)
   end function leaf_h_guess

   !> indices and distances of the particles of the gathered leaves within rs of x
   subroutine filter_leaves(leaves, pos, x, rs, sub, nbk, nbr, nnb)
      type(tree_nodes_t), intent(in) :: leaves
      real(dp), intent(in) :: pos(:, :), x(3), rs
      integer, allocatable, intent(inout) :: sub(:), nbk(:)
      real(dp), allocatable, intent(inout) :: nbr(:)
      integer, intent(out) :: nnb
      integer :: j, k, ns, js
      real(dp) :: d(3), r2, rs2
      rs2 = rs*rs
      nnb = 0
      call tree_nodes_near(leaves, x, rs, .false., sub, ns)
      do js = 1, ns
         j = sub(js)
         ! one slot more than the leaf's particles: each is written at nnb + 1 and kept by
         ! advancing nnb, branch-free (the test is unpredictable)
         if (nnb + leaves%last(j) - leaves%first(j) + 2 > size(nbk)) &
            call grow_neighbour_buffer(nbk, nbr, nnb + leaves%last(j) - leaves%first(j) + 2)
         do k = leaves%first(j), leaves%last(j)
            d = pos(:, k) - x
            r2 = d(1)*d(1) + d(2)*d(2) + d(3)*d(3)
            nbk(nnb + 1) = k
            nbr(nnb + 1) = sqrt(r2)
            nnb = nnb + merge(1, 0, r2 < rs2)
         end do
      end do
   end subroutine filter_leaves

   !> enlarge a thread's neighbour buffer (indices, a real per entry) to at least need
   !! entries, keeping its contents (rare; also hydro.f90's)
   subroutine grow_neighbour_buffer(nbk, nbr, need)
      integer, allocatable, intent(inout) :: nbk(:)
      real(dp), allocatable, intent(inout) :: nbr(:)
      integer, intent(in) :: need
      integer, allocatable :: ik(:)
      real(dp), allocatable :: rk(:)
      integer :: cap
      cap = size(nbk)
      do while (cap < need)
         cap = 2*cap
      end do
      allocate (ik(cap), rk(cap))
      ik(1:size(nbk)) = nbk
      rk(1:size(nbr)) = nbr
      call move_alloc(ik, nbk)
      call move_alloc(rk, nbr)
   end subroutine grow_neighbour_buffer

   !> sum_b m_b W(r_ab, h) and sum_b m_b dW/dh over the neighbour list
   pure subroutine sums(mass, nbk, nbr, nnb, h, rhos, drhodh)
      real(dp), intent(in) :: mass(:)
      integer, intent(in) :: nbk(:), nnb
      real(dp), intent(in) :: nbr(:), h
      real(dp), intent(out) :: rhos, drhodh
      integer :: j
      real(dp) :: hinv, q, f, df, sw, sd
      hinv = 1.0_dp/h
      sw = 0.0_dp
      sd = 0.0_dp
      do j = 1, nnb
         q = nbr(j)*hinv
         if (q < kernel_radius) then
            call kernel_f_df(q, f, df)
            sw = sw + mass(nbk(j))*f
            sd = sd - mass(nbk(j))*(3.0_dp*f + q*df)
         end if
      end do
      rhos = kernel_norm*sw*hinv**3
      drhodh = kernel_norm*sd*hinv**4
   end subroutine sums

   subroutine final_sums(n, a, pos, mass, vel, nbk, nbr, nnb, h, rho, omega, divv, curlv, zeta)
      integer, intent(in) :: n, a, nbk(:), nnb
      real(dp), intent(in) :: pos(3, n), mass(n), vel(3, n), nbr(:), h
      real(dp), intent(out) :: rho, omega, divv, curlv, zeta
      integer :: j, k
      real(dp) :: hinv, q, f, df, sw, sd, r, dx(3), dv(3), va(3), fm, sdiv, scurl(3), sz
      hinv = 1.0_dp/h
      va = vel(:, a)
      sw = 0.0_dp
      sd = 0.0_dp
      sdiv = 0.0_dp
      scurl = 0.0_dp
      sz = 0.0_dp
      do j = 1, nnb
         r = nbr(j)
         q = r*hinv
         if (q < kernel_radius) then
            k = nbk(j)
            call kernel_f_df(q, f, df)
            sw = sw + mass(k)*f
            sd = sd - mass(k)*(3.0_dp*f + q*df)
            if (k /= a) sz = sz + mass(k)*soft_dphidh(r, h)
            if (r > 0.0_dp) then
               ! m_b F_ab / r with grad_a W_ab = F_ab (r_a - r_b)/r
               fm = mass(k)*df/r
               dx = pos(:, a) - pos(:, k)
               dv = va - vel(:, k)
               sdiv = sdiv + fm*(dv(1)*dx(1) + dv(2)*dx(2) + dv(3)*dx(3))
               scurl(1) = scurl(1) + fm*(dv(2)*dx(3) - dv(3)*dx(2))
               scurl(2) = scurl(2) + fm*(dv(3)*dx(1) - dv(1)*dx(3))
               scurl(3) = scurl(3) + fm*(dv(1)*dx(2) - dv(2)*dx(1))
            end if
         end if
      end do
      rho = kernel_norm*sw*hinv**3
      omega = 1.0_dp + h/(3.0_dp*rho)*kernel_norm*sd*hinv**4
      ! the kernel gradient carries 1/(pi h^4)
      divv = -kernel_norm*hinv**4*sdiv/(omega*rho)
      zeta = -h/(3.0_dp*rho)*sz
      curlv = kernel_norm*hinv**4*sqrt(scurl(1)**2 + scurl(2)**2 + scurl(3)**2)/(omega*rho)
   end subroutine final_sums

end module density
