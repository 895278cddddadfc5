!> gravity: kernel-softened Newtonian self-gravity (G = 1), by a quadrupole tree walk
!! and by direct summation with the same softening (for tests).
!!
!! Pair interaction (both routines, gravity_pair; the softened part kernel.f90
!! soft_pair_force_phi): the acceleration of a by b is
!!   -m_b (1/2)[phi'(r,h_a) + phi'(r,h_b)] (r_a - r_b)/r,   potential m_b (1/2)[phi(r,h_a) + phi(r,h_b)]
!! with the cubic-spline softened phi of kernel.f90 (exactly -1/r beyond 2h), so forces are
!! antisymmetric and momentum is conserved pair by pair. The self pair is excluded.
!!
!! Tree walk (Barnes 1990 group walk; tree.f90 tree_walk): one walk per leaf of the tree
!! ("group"), shared by its particles. A node is accepted as a multipole when
!!   (1) it lies farther than kernel_radius max(hmax_group, hmax_node) from the group's
!!       box (so every pair in it is unsoftened), and
!!   (2) rmax_node < theta * d, d = distance from the node's centre of mass to the group
!!       box (rmax bounds the node's extent about its centre of mass).
!! Otherwise it is opened. Opened leaves beyond the group's softening range are summed
!! particle by particle without softening; those within it ("near" leaves) are decided per
!! particle: the leaf's quadrupole if the leaf is beyond that particle's softening range
!! and passes (2) seen from the particle, else its particles with softening where
!! r < kernel_radius max(h_a, h_b).
!! Accepted nodes contribute monopole + traceless quadrupole,
!!   phi = -M/r - (1/2) d.Q.d / r^5,   a = -M d/r^3 + Q.d/r^5 - (5/2)(d.Q.d) d/r^7.
!! theta = 0 gives the direct sum. Only active particles are evaluated (block steps).
!!
!! Near pairs left Newtonian (optional near_newtonian; the engine's choice,
!! docs/decisions/gravity-softening-in-hydro.md): the near leaves' particles are summed as
!! point masses, -m_b/r^3 (r_a - r_b) and -m_b/r, with 1/r capped at newton_rinv_cap(h_a)
!! and coincident pairs (r = 0) left to hydro, in a vectorised loop like the far particles'.
!! Every pair with r < kernel_radius max(h_a, h_b) is such a near pair (by (1) and the near
!! leaves' test), and the hydro pair loop, which visits exactly those pairs, adds
!! kernel.f90 soft_pair_correction (softened minus capped Newtonian) to them: the sum is
!! the softened interaction above, to round-off. Without it the tree sums are complete.
!!
!! References: Barnes & Hut (1986, Nature 324, 446); Barnes (1990, JCP 87, 161);
!! Hernquist (1987, ApJS 64, 715) quadrupole; Price & Monaghan (2007, MNRAS 374, 1347).
module gravity
   use kinds, only: dp, flag_kind
   use kernel, only: kernel_radius, soft_pair_force_phi, newton_rinv_cap
   use tree, only: tree_t, tree_nodes_t, tree_walk, tree_size, tree_leaf_count, tree_leaf_info
   implicit none
   private

   !> default opening parameter; see benchmarks/tree_gravity_accuracy.py
   real(dp), parameter, public :: theta_default = 0.5_dp
   integer, parameter, public :: gravity_err_input = 1

   public :: gravity_tree, gravity_direct, gravity_pair

   integer, parameter :: initial_capacity = 2048

   !> per-thread interaction lists of one group walk (grown on demand, kept between groups)
   type :: interaction_lists_t
      type(tree_nodes_t) :: accepted         !< nodes taken as multipoles (moments(:,1:10))
      type(tree_nodes_t) :: far_leaves       !< opened leaves beyond the group's softening range
      type(tree_nodes_t) :: near             !< leaves within softening range of the group
      real(dp), allocatable :: far(:, :)     !< (:,4) x, y, z, m of unsoftened particles
   end type interaction_lists_t

contains

   !> softened pair term: fr multiplies m_b (r_a - r_b) in the acceleration of a, phi is
   !! the potential per unit m_b
   pure subroutine gravity_pair(r, ha, hb, fr, phi)
      real(dp), intent(in) :: r, ha, hb
      real(dp), intent(out) :: fr, phi
      real(dp) :: rinv
      ! r = 0 (coincident particles) is fine: rinv is used only for q >= 1
      rinv = 1.0_dp/max(r, tiny(1.0_dp))
      if (r >= kernel_radius*max(ha, hb)) then
         fr = rinv*rinv*rinv
         phi = -rinv
      else
         call soft_pair_force_phi(r, 1.0_dp/ha, 1.0_dp/hb, rinv, fr, phi)
      end if
   end subroutine gravity_pair

   !> Tree accelerations acc(3,n) and potentials pot(n) of the active particles; the
   !! others are left untouched. All arrays in tree order; the tree's nodes must describe
   !! the current positions, masses and h (tree_build / tree_refresh / density_solve).
   !! near_newtonian (default .false.): see the module header; the caller then completes
   !! the softened pairs (hydro.f90 with pot_gravity).
   subroutine gravity_tree(t, n, pos, mass, h, active, theta, acc, pot, ierr, near_newtonian)
      type(tree_t), intent(in) :: t
      integer, intent(in) :: n
      real(dp), intent(in) :: pos(3, n), mass(n), h(n)
      logical(flag_kind), intent(in) :: active(n)
      real(dp), intent(in) :: theta
      real(dp), intent(inout) :: acc(3, n), pot(n)
      integer, intent(out) :: ierr
      logical, intent(in), optional :: near_newtonian
      type(interaction_lists_t) :: lists
      integer :: il
      logical :: newtonian
      ierr = 0
      newtonian = .false.
      if (present(near_newtonian)) newtonian = near_newtonian
      if (n /= tree_size(t) .or. .not. (theta >= 0.0_dp)) then
         ierr = gravity_err_input
         return
      end if
      !$omp parallel private(lists)
      allocate (lists%far(initial_capacity, 4))
      !$omp do schedule(dynamic, 2)
      do il = 1, tree_leaf_count(t)
         call group_gravity(t, il, n, pos, mass, h, active, theta, newtonian, acc, pot, lists)
      end do
      !$omp end do
      deallocate (lists%far)
      !$omp end parallel
   end subroutine gravity_tree

   !> grow a (:, m) buffer so that it holds at least need rows
   subroutine ensure(buf, need)
      real(dp), allocatable, intent(inout) :: buf(:, :)
      integer, intent(in) :: need
      real(dp), allocatable :: tmp(:, :)
      integer :: cap
      cap = size(buf, 1)
      if (need <= cap) return
      do while (cap < need)
         cap = 2*cap
      end do
      allocate (tmp(cap, size(buf, 2)))
      tmp(1:size(buf, 1), :) = buf
      call move_alloc(tmp, buf)
   end subroutine ensure

   !> One walk for the group leaf il (tree.f90 tree_walk), then the sums for its active
   !! particles: accepted nodes (quadrupole), far particles (opened leaves beyond softening
   !! range of the whole group: plain Newtonian) and near leaves (softening tested per pair).
   subroutine group_gravity(t, il, n, pos, mass, h, active, theta, newtonian, acc, pot, lists)
      type(tree_t), intent(in) :: t
      integer, intent(in) :: il, n
      real(dp), intent(in) :: pos(3, n), mass(n), h(n)
      logical(flag_kind), intent(in) :: active(n)
      real(dp), intent(in) :: theta
      logical, intent(in) :: newtonian
      real(dp), intent(inout) :: acc(3, n), pot(n)
      type(interaction_lists_t), intent(inout) :: lists
      integer :: a, j, k, nf, first, last
      real(dp) :: glo(3), ghi(3), ghmax
      logical :: any_active

      call tree_leaf_info(t, il, first, last, glo, ghi, ghmax)
      any_active = any(active(first:last))
      if (.not. any_active) return
      call tree_walk(t, glo, ghi, kernel_radius*ghmax, .true., lists%near, theta, lists%accepted, &
                     lists%far_leaves)
      nf = 0
      do j = 1, lists%far_leaves%count
         if (nf + lists%far_leaves%last(j) - lists%far_leaves%first(j) + 1 > size(lists%far, 1)) &
            call ensure(lists%far, nf + lists%far_leaves%last(j) - lists%far_leaves%first(j) + 1)
         do k = lists%far_leaves%first(j), lists%far_leaves%last(j)
            nf = nf + 1
            lists%far(nf, 1:3) = pos(:, k)
            lists%far(nf, 4) = mass(k)
         end do
      end do
      do a = first, last
         if (active(a)) call particle_sums(a, n, pos, mass, h, theta*theta, newtonian, lists, nf, &
                                           acc(:, a), pot(a))
      end do
   end subroutine group_gravity

   !> acceleration and potential of particle a from the interaction lists of its group
   !! (newtonian: the near pairs as point masses, module header)
   subroutine particle_sums(a, n, pos, mass, h, theta2, newtonian, lists, nf, acc_a, pot_a)
      integer, intent(in) :: a, n, nf
      real(dp), intent(in) :: pos(3, n), mass(n), h(n), theta2
      logical, intent(in) :: newtonian
      type(interaction_lists_t), intent(in) :: lists
      real(dp), intent(out) :: acc_a(3), pot_a
      integer :: j, k, nn
      real(dp) :: g(3), rs, xa(3), ha, phi
      real(dp) :: d(3), r2, rinv, r2inv, r3inv, qd(3), dqd, fr, ph, ax, ay, az, q5, r, rcap
      xa = pos(:, a)
      ha = h(a)
      rcap = newton_rinv_cap(ha)
      ax = 0.0_dp
      ay = 0.0_dp
      az = 0.0_dp
      phi = 0.0_dp
      nn = lists%accepted%count
      associate (mp => lists%accepted%moments)
         !$omp simd private(d, r2inv, rinv, r3inv, qd, dqd, q5, fr) reduction(+:ax, ay, az, phi)
         do j = 1, nn
            d(1) = xa(1) - mp(j, 1)
            d(2) = xa(2) - mp(j, 2)
            d(3) = xa(3) - mp(j, 3)
            r2inv = 1.0_dp/(d(1)*d(1) + d(2)*d(2) + d(3)*d(3))
            rinv = sqrt(r2inv)
            r3inv = rinv*r2inv
            qd(1) = mp(j, 5)*d(1) + mp(j, 8)*d(2) + mp(j, 9)*d(3)
            qd(2) = mp(j, 8)*d(1) + mp(j, 6)*d(2) + mp(j, 10)*d(3)
            qd(3) = mp(j, 9)*d(1) + mp(j, 10)*d(2) + mp(j, 7)*d(3)
            dqd = d(1)*qd(1) + d(2)*qd(2) + d(3)*qd(3)
            q5 = r3inv*r2inv
            fr = mp(j, 4)*r3inv + 2.5_dp*dqd*q5*r2inv
            ax = ax - fr*d(1) + q5*qd(1)
            ay = ay - fr*d(2) + q5*qd(2)
            az = az - fr*d(3) + q5*qd(3)
            phi = phi - mp(j, 4)*rinv - 0.5_dp*dqd*q5
         end do
      end associate
      !$omp simd private(d, r2inv, rinv, ph, fr) reduction(+:ax, ay, az, phi)
      do j = 1, nf
         d(1) = xa(1) - lists%far(j, 1)
         d(2) = xa(2) - lists%far(j, 2)
         d(3) = xa(3) - lists%far(j, 3)
         r2inv = 1.0_dp/(d(1)*d(1) + d(2)*d(2) + d(3)*d(3))
         rinv = sqrt(r2inv)
         ph = lists%far(j, 4)*rinv
         fr = ph*r2inv
         ax = ax - fr*d(1)
         ay = ay - fr*d(2)
         az = az - fr*d(3)
         phi = phi - ph
      end do
      associate (near => lists%near)
         do j = 1, near%count
            g = max(0.0_dp, near%lo(:, j) - xa, xa - near%hi(:, j))
            rs = kernel_radius*max(ha, near%hmax(j))
            if (g(1)*g(1) + g(2)*g(2) + g(3)*g(3) >= rs*rs) then
               ! beyond softening for this particle: the leaf's quadrupole if it passes
               ! the opening criterion seen from the particle, else its particles
               d = xa - near%com(:, j)
               r2 = d(1)*d(1) + d(2)*d(2) + d(3)*d(3)
               if (near%rmax(j)**2 < theta2*r2) then
                  r2inv = 1.0_dp/r2
                  rinv = sqrt(r2inv)
                  r3inv = rinv*r2inv
                  qd(1) = near%quad(1, j)*d(1) + near%quad(4, j)*d(2) + near%quad(5, j)*d(3)
                  qd(2) = near%quad(4, j)*d(1) + near%quad(2, j)*d(2) + near%quad(6, j)*d(3)
                  qd(3) = near%quad(5, j)*d(1) + near%quad(6, j)*d(2) + near%quad(3, j)*d(3)
                  dqd = d(1)*qd(1) + d(2)*qd(2) + d(3)*qd(3)
                  q5 = r3inv*r2inv
                  fr = near%mass(j)*r3inv + 2.5_dp*dqd*q5*r2inv
                  ax = ax - fr*d(1) + q5*qd(1)
                  ay = ay - fr*d(2) + q5*qd(2)
                  az = az - fr*d(3) + q5*qd(3)
                  phi = phi - near%mass(j)*rinv - 0.5_dp*dqd*q5
                  cycle
               end if
               !$omp simd private(d, r2inv, rinv, ph, fr) reduction(+:ax, ay, az, phi)
               do k = near%first(j), near%last(j)
                  d = xa - pos(:, k)
                  r2inv = 1.0_dp/(d(1)*d(1) + d(2)*d(2) + d(3)*d(3))
                  rinv = sqrt(r2inv)
                  ph = mass(k)*rinv
                  fr = ph*r2inv
                  ax = ax - fr*d(1)
                  ay = ay - fr*d(2)
                  az = az - fr*d(3)
                  phi = phi - ph
               end do
            else if (newtonian) then
               ! point masses; hydro.f90 adds the softening (module header)
               !$omp simd private(d, r2, rinv, ph) reduction(+:ax, ay, az, phi)
               do k = near%first(j), near%last(j)
                  d = xa - pos(:, k)
                  r2 = d(1)*d(1) + d(2)*d(2) + d(3)*d(3)
                  rinv = min(sqrt(1.0_dp/max(r2, tiny(1.0_dp))), rcap)
                  ph = mass(k)*rinv
                  if (r2 <= 0.0_dp) ph = 0.0_dp
                  ax = ax - ph*rinv*rinv*d(1)
                  ay = ay - ph*rinv*rinv*d(2)
                  az = az - ph*rinv*rinv*d(3)
                  phi = phi - ph
               end do
            else
               do k = near%first(j), near%last(j)
                  if (k == a) cycle
                  d = xa - pos(:, k)
                  r = sqrt(d(1)*d(1) + d(2)*d(2) + d(3)*d(3))
                  call gravity_pair(r, ha, h(k), fr, ph)
                  fr = fr*mass(k)
                  ax = ax - fr*d(1)
                  ay = ay - fr*d(2)
                  az = az - fr*d(3)
                  phi = phi + mass(k)*ph
               end do
            end if
         end do
      end associate
      acc_a(1) = ax
      acc_a(2) = ay
      acc_a(3) = az
      pot_a = phi
   end subroutine particle_sums

   !> Direct O(n^2) sum with the same pair softening, all particles
   subroutine gravity_direct(n, pos, mass, h, acc, pot)
      integer, intent(in) :: n
      real(dp), intent(in) :: pos(3, n), mass(n), h(n)
      real(dp), intent(out) :: acc(3, n), pot(n)
      integer :: a, b
      real(dp) :: d(3), ax(3), phi, fr, ph
      !$omp parallel do schedule(dynamic, 16) private(b, d, ax, phi, fr, ph)
      do a = 1, n
         ax = 0.0_dp
         phi = 0.0_dp
         do b = 1, n
            if (b == a) cycle
            d = pos(:, a) - pos(:, b)
            call gravity_pair(sqrt(d(1)*d(1) + d(2)*d(2) + d(3)*d(3)), h(a), h(b), fr, ph)
            ax = ax - mass(b)*fr*d
            phi = phi + mass(b)*ph
         end do
         acc(:, a) = ax
         pot(a) = phi
      end do
      !$omp end parallel do
   end subroutine gravity_direct

end module gravity
