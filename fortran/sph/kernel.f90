!> kernel: the M4 cubic-spline SPH kernel in three dimensions and the gravitational
!! softening that matches it (the potential of a sphere whose density is the kernel).
!!
!! W(r,h) = f(q)/(pi h^3), q = r/h, compact support 2h, with
!!   f(q) = 1 - 3/2 q^2 + 3/4 q^3     (0 <= q < 1)
!!        = 1/4 (2 - q)^3             (1 <= q < 2)
!! and h = eta (m/rho)^(1/3), eta = 1.2 (about 58 neighbours). The choice is recorded in
!! docs/decisions/kernel.md.
!!
!! Softened gravity: phi(r,h) is the potential per unit source mass of a kernel-shaped
!! mass distribution; it is -1/r for r >= 2h, so pairs beyond the kernel support are
!! exactly Newtonian and the tree needs no softening outside 2 max(h_a, h_b).
!! soft_pair_correction is the softened pair minus the point-mass pair, with 1/r capped at
!! newton_rinv_cap(h_a) = 1/(newton_cap_fraction h_a) (it vanishes for r >= 2 max(h_a, h_b)):
!! the engine's tree sums near pairs as point masses and the hydro pair loop adds it
!! (gravity.f90, docs/decisions/gravity-softening-in-hydro.md). The cap keeps both terms
!! finite and their cancellation within a factor 1/newton_cap_fraction^2 of round-off.
!!
!! References: Monaghan & Lattanzio (1985, A&A 149, 135); Price (2012, JCP 231, 759) §2;
!! Price & Monaghan (2007, MNRAS 374, 1347) App. A (softening, its h derivative).
module kernel
   use kinds, only: dp
   implicit none
   private

   real(dp), parameter :: pi = 3.14159265358979323846_dp
   !> kernel support radius in units of h
   real(dp), parameter, public :: kernel_radius = 2.0_dp
   !> default h / (m/rho)^(1/3)
   real(dp), parameter, public :: eta_default = 1.2_dp
   !> normalisation of W in 3D
   real(dp), parameter, public :: kernel_norm = 1.0_dp/pi
   !> r / h_a below which the point-mass stand-in of a softened pair keeps 1/r fixed
   real(dp), parameter :: newton_cap_fraction = 0.1_dp

   public :: kernel_f_df, kernel_w, kernel_dwdr, kernel_dwdh
   public :: soft_phi, soft_dphidr, soft_dphidh, soft_force_phi, soft_force_phi_fast, soft_pair_force_phi
   public :: newton_rinv_cap, soft_pair_correction

contains

   !> dimensionless kernel f(q) and its derivative df/dq; zero for q >= 2
   pure subroutine kernel_f_df(q, f, df)
      real(dp), intent(in) :: q
      real(dp), intent(out) :: f, df
      real(dp) :: t
      if (q < 1.0_dp) then
         f = 1.0_dp - 1.5_dp*q*q + 0.75_dp*q*q*q
         df = q*(-3.0_dp + 2.25_dp*q)
      else if (q < 2.0_dp) then
         t = 2.0_dp - q
         f = 0.25_dp*t*t*t
         df = -0.75_dp*t*t
      else
         f = 0.0_dp
         df = 0.0_dp
      end if
   end subroutine kernel_f_df

   !> W(r, h)
   pure function kernel_w(r, h) result(w)
      real(dp), intent(in) :: r, h
      real(dp) :: w, f, df
      call kernel_f_df(r/h, f, df)
      w = kernel_norm*f/(h*h*h)
   end function kernel_w

   !> dW/dr at fixed h (<= 0)
   pure function kernel_dwdr(r, h) result(dw)
      real(dp), intent(in) :: r, h
      real(dp) :: dw, f, df
      call kernel_f_df(r/h, f, df)
      dw = kernel_norm*df/(h*h*h*h)
   end function kernel_dwdr

   !> dW/dh at fixed r: -(3 f + q f')/(pi h^4)
   pure function kernel_dwdh(r, h) result(dw)
      real(dp), intent(in) :: r, h
      real(dp) :: dw, f, df, q
      q = r/h
      call kernel_f_df(q, f, df)
      dw = -kernel_norm*(3.0_dp*f + q*df)/(h*h*h*h)
   end function kernel_dwdh

   !> softened potential per unit source mass, phi(r, h) (= -1/r for r >= 2h)
   pure function soft_phi(r, h) result(phi)
      real(dp), intent(in) :: r, h
      real(dp) :: phi, q, q2
      q = r/h
      q2 = q*q
      if (q < 1.0_dp) then
         phi = (q2*(2.0_dp/3.0_dp - q2*(0.3_dp - 0.1_dp*q)) - 1.4_dp)/h
      else if (q < 2.0_dp) then
         phi = (q2*(4.0_dp/3.0_dp - q + q2*(0.3_dp - q/30.0_dp)) - 1.6_dp &
                + 1.0_dp/(15.0_dp*q))/h
      else
         phi = -1.0_dp/r
      end if
   end function soft_phi

   !> d phi / dr (>= 0; = 1/r^2 for r >= 2h). The acceleration of a by b is
   !! -m_b dphi/dr (r_a - r_b)/r.
   pure function soft_dphidr(r, h) result(dphi)
      real(dp), intent(in) :: r, h
      real(dp) :: dphi, fr, phi
      call soft_force_phi(r, h, fr, phi)
      dphi = fr*r
   end function soft_dphidr

   !> d phi / dh at fixed r (zero for r >= 2h)
   pure function soft_dphidh(r, h) result(dphi)
      real(dp), intent(in) :: r, h
      real(dp) :: dphi, q, q2
      q = r/h
      q2 = q*q
      ! phi = g(q)/h  =>  dphi/dh = -(g + q g')/h^2
      if (q < 1.0_dp) then
         dphi = -(q2*(2.0_dp - q2*(1.5_dp - 0.6_dp*q)) - 1.4_dp)/(h*h)
      else if (q < 2.0_dp) then
         dphi = -(q2*(4.0_dp - 4.0_dp*q + q2*(1.5_dp - 0.2_dp*q)) - 1.6_dp)/(h*h)
      else
         dphi = 0.0_dp
      end if
   end function soft_dphidh

   !> fr = (dphi/dr)/r (finite at r = 0) and phi, in one evaluation for the hot loops
   pure subroutine soft_force_phi(r, h, fr, phi)
      real(dp), intent(in) :: r, h
      real(dp), intent(out) :: fr, phi
      real(dp) :: q, q2, hinv, h3inv
      hinv = 1.0_dp/h
      q = r*hinv
      q2 = q*q
      if (q < 1.0_dp) then
         h3inv = hinv*hinv*hinv
         fr = h3inv*(4.0_dp/3.0_dp - q2*(1.2_dp - 0.5_dp*q))
         phi = (q2*(2.0_dp/3.0_dp - q2*(0.3_dp - 0.1_dp*q)) - 1.4_dp)*hinv
      else if (q < 2.0_dp) then
         h3inv = hinv*hinv*hinv
         fr = h3inv*(8.0_dp/3.0_dp - 3.0_dp*q + q2*(1.2_dp - q/6.0_dp) &
                     - 1.0_dp/(15.0_dp*q2*q))
         phi = (q2*(4.0_dp/3.0_dp - q + q2*(0.3_dp - q/30.0_dp)) - 1.6_dp &
                + 1.0_dp/(15.0_dp*q))*hinv
      else
         fr = 1.0_dp/(r*r*r)
         phi = -1.0_dp/r
      end if
   end subroutine soft_force_phi

   !> soft_force_phi without divisions, for the hot loops: q = r/h, hinv = 1/h and
   !! rinv = 1/r given (rinv is used only for q >= 1, so r = 0 is allowed with any rinv)
   pure subroutine soft_force_phi_fast(q, hinv, rinv, fr, phi)
      real(dp), intent(in) :: q, hinv, rinv
      real(dp), intent(out) :: fr, phi
      real(dp) :: q2, h3inv
      q2 = q*q
      h3inv = hinv*hinv*hinv
      if (q < 1.0_dp) then
         fr = h3inv*(4.0_dp/3.0_dp - q2*(1.2_dp - 0.5_dp*q))
         phi = (q2*(2.0_dp/3.0_dp - q2*(0.3_dp - 0.1_dp*q)) - 1.4_dp)*hinv
      else if (q < 2.0_dp) then
         ! h^-3/(15 q^3) = 1/(15 r^3) and h^-1/(15 q) = 1/(15 r)
         fr = h3inv*(8.0_dp/3.0_dp - 3.0_dp*q + q2*(1.2_dp - q/6.0_dp)) &
              - rinv*rinv*rinv/15.0_dp
         phi = (q2*(4.0_dp/3.0_dp - q + q2*(0.3_dp - q/30.0_dp)) - 1.6_dp)*hinv + rinv/15.0_dp
      else
         fr = rinv*rinv*rinv
         phi = -rinv
      end if
   end subroutine soft_force_phi_fast

   !> the pair softening of self-gravity, the mean of soft_force_phi_fast at h_a and h_b
   !! (r, 1/h_a, 1/h_b, 1/r): fr multiplies m_b (r_a - r_b), phi per unit m_b
   pure subroutine soft_pair_force_phi(r, hainv, hbinv, rinv, fr, phi)
      real(dp), intent(in) :: r, hainv, hbinv, rinv
      real(dp), intent(out) :: fr, phi
      real(dp) :: fa, pa, fb, pb
      call soft_force_phi_fast(r*hainv, hainv, rinv, fa, pa)
      call soft_force_phi_fast(r*hbinv, hbinv, rinv, fb, pb)
      fr = 0.5_dp*(fa + fb)
      phi = 0.5_dp*(pa + pb)
   end subroutine soft_pair_force_phi

   !> the largest 1/r of the point-mass stand-in of a pair of particle a (module header)
   pure function newton_rinv_cap(ha) result(rcap)
      real(dp), intent(in) :: ha
      real(dp) :: rcap
      rcap = 1.0_dp/(newton_cap_fraction*ha)
   end function newton_rinv_cap

   !> soft_pair_force_phi minus the point-mass pair with 1/r capped at rcap
   !! (newton_rinv_cap(h_a)): fr multiplies m_b (r_a - r_b) in the acceleration of a, phi
   !! is per unit m_b. Arguments as soft_pair_force_phi (r > 0).
   pure subroutine soft_pair_correction(r, hainv, hbinv, rinv, rcap, fr, phi)
      real(dp), intent(in) :: r, hainv, hbinv, rinv, rcap
      real(dp), intent(out) :: fr, phi
      real(dp) :: rn
      call soft_pair_force_phi(r, hainv, hbinv, rinv, fr, phi)
      rn = min(rinv, rcap)
      fr = fr - rn*rn*rn
      phi = phi + rn
   end subroutine soft_pair_correction

end module kernel
