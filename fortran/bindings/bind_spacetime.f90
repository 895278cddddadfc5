!> bind_spacetime: flat f2py entry points over the spacetime and acceleration modules.
!! Arguments are explicit-shape arrays and scalars of iso_c_binding kinds only
!! (see BUILD-NOTES: f2py maps imported real(dp) to a C float); n points at once.
module bind_spacetime
   use iso_c_binding, only: c_double, c_int
   use spacetime, only: acceleration_fn, select_acceleration, coords_newton, coords_bl, coords_ks
   use spacetime_kerr_bl, only: kerr_bl_metric
   use spacetime_kerr_ks, only: kerr_ks_metric
   use kerr_geometry, only: kerr_radius
   use relativistic_acceleration, only: metric_acceleration
   implicit none
   private
   public :: metric_at, acceleration_at, acceleration_full_metric_at, radius_at

contains

   !> g, g^{-1} and d_i g at n points; coords: 2 = BL, 3 = KS. ierr = 1 on a bad coords.
   subroutine metric_at(n, coords, spin, x, g, ginv, dg, ierr)
      integer(c_int), intent(in) :: n, coords
      real(c_double), intent(in) :: spin, x(3, n)
      real(c_double), intent(out) :: g(4, 4, n), ginv(4, 4, n), dg(4, 4, 3, n)
      integer(c_int), intent(out) :: ierr
      integer :: k
      ierr = 0
      if (coords /= coords_bl .and. coords /= coords_ks) then
         ierr = 1
         return
      end if
      !$omp parallel do schedule(static)
      do k = 1, n
         if (coords == coords_bl) then
            call kerr_bl_metric(spin, x(:, k), g(:, :, k), ginv(:, :, k), dg(:, :, :, k))
         else
            call kerr_ks_metric(spin, x(:, k), g(:, :, k), ginv(:, :, k), dg(:, :, :, k))
         end if
      end do
      !$omp end parallel do
   end subroutine metric_at

   !> eq. (3.16) at n states with force covectors force(0:3, n); coords 1 = Newtonian, 2 = BL, 3 = KS
   subroutine acceleration_at(n, coords, spin, x, v, force, acc, lorentz, ierr)
      integer(c_int), intent(in) :: n, coords
      real(c_double), intent(in) :: spin, x(3, n), v(3, n), force(4, n)
      real(c_double), intent(out) :: acc(3, n), lorentz(n)
      integer(c_int), intent(out) :: ierr
      procedure(acceleration_fn), pointer :: accel
      integer :: k
      ierr = 0
      if (coords < coords_newton .or. coords > coords_ks) then
         ierr = 1
         return
      end if
      call select_acceleration(coords, accel)
      !$omp parallel do schedule(static)
      do k = 1, n
         call accel(spin, x(:, k), v(:, k), force(:, k), acc(:, k), lorentz(k))
      end do
      !$omp end parallel do
   end subroutine acceleration_at

   !> eq. (3.16) through the full matrices g, g^{-1}, d_i g (the general form of
   !! relativistic_acceleration, not the engine's outer-product path): the reference that
   !! the engine's accelerations are tested against; coords 2 = BL, 3 = KS
   subroutine acceleration_full_metric_at(n, coords, spin, x, v, force, acc, lorentz, ierr)
      integer(c_int), intent(in) :: n, coords
      real(c_double), intent(in) :: spin, x(3, n), v(3, n), force(4, n)
      real(c_double), intent(out) :: acc(3, n), lorentz(n)
      integer(c_int), intent(out) :: ierr
      real(c_double) :: g(4, 4), ginv(4, 4), dg(4, 4, 3)
      integer :: k
      ierr = 0
      if (coords /= coords_bl .and. coords /= coords_ks) then
         ierr = 1
         return
      end if
      do k = 1, n
         if (coords == coords_bl) then
            call kerr_bl_metric(spin, x(:, k), g, ginv, dg)
         else
            call kerr_ks_metric(spin, x(:, k), g, ginv, dg)
         end if
         call metric_acceleration(g, ginv, dg, v(:, k), force(:, k), acc(:, k), lorentz(k))
      end do
   end subroutine acceleration_full_metric_at

   !> Kerr radial coordinate r(x) of eq. (B.2) at n points
   subroutine radius_at(n, spin, x, r)
      integer(c_int), intent(in) :: n
      real(c_double), intent(in) :: spin, x(3, n)
      real(c_double), intent(out) :: r(n)
      integer :: k
      do k = 1, n
         r(k) = kerr_radius(spin, x(:, k))
      end do
   end subroutine radius_at

end module bind_spacetime
