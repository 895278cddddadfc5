!> hydro: SPH momentum and energy equations with grad-h terms, artificial viscosity with
!! two switches for alpha (Cullen & Dehnen 2010 in the form of Price et al. 2018; Morris &
!! Monaghan 1997), the Balsara (1995) limiter, and the signal velocity for the Courant
!! condition.
!!
!! With A_a = P_a/(Omega_a rho_a^2), F_ab(h) = dW/dr(r_ab, h) (<= 0), e_ab = (r_a - r_b)/r_ab,
!! v_ab = v_a - v_b and w_ab = v_ab . e_ab (Springel & Hernquist 2002; Price 2012, eqs. 35, 39):
!!   pressure:  a_a  = -sum_b m_b [A_a F_ab(h_a) + A_b F_ab(h_b)] e_ab
!!              du_a/dt = A_a sum_b m_b w_ab F_ab(h_a)
!!   viscosity (Springel 2005, MNRAS 364, 1105, eqs. 13-14), for approaching pairs w_ab < 0:
!!              Pi_ab = -(1/2) alpha_ab v_sig,ab w_ab / rho_ab,  v_sig,ab = c_a + c_b - 3 w_ab,
!!              alpha_ab = (alpha_a f_a + alpha_b f_b)/2, rho_ab = (rho_a + rho_b)/2,
!!              Fbar_ab = (F_ab(h_a) + F_ab(h_b))/2,
!!              a_a  = -sum_b m_b Pi_ab Fbar_ab e_ab,   du_a/dt = (1/2) sum_b m_b Pi_ab w_ab Fbar_ab
!! Pairs interact when r_ab < 2 max(h_a, h_b); every term is antisymmetric (forces) or
!! pairs with its partner (energy), so sum_a m_a a_a = 0 and
!! sum_a m_a (v_a . a_a + du_a/dt) = 0 hold to round-off.
!!
!! Relativistic runs (optional argument lorentz = Gamma): the SPH sums use the coordinate
!! density D = Gamma rho, so the pressure term takes P/D = (gamma - 1) u/Gamma, while the
!! sound speed is that of the fluid, c = c(u) (docs/decisions/relativistic-coupling.md).
!! Without lorentz, Gamma = 1.
!!
!! Outputs: acc_sph is the SPH acceleration, pressure (the grad-h estimate of -grad P / rho)
!! plus viscosity, or the pressure part alone when the optional acc_visc is given for the
!! viscous part (tests); dudt the total (pressure + shock heating). All particle arrays are
!! in tree order (tree.f90).
!! The viscosity's signal speed is the pair's v_ab = c_a + c_b - 3 min(w_ab, 0) (Monaghan 1997).
!! The timestep's (output vsig) is the largest one-sided speed over the neighbours,
!!   vsig_a = max(c_a, max_b [max(c_a, c_b) - 2 min(w_ab, 0)]),  dt = C h_a / vsig_a,
!! the convention of Phantom (Price et al. 2018, eq. 73 with alpha = 1, beta = 2), on which
!! published Courant factors (0.3) are set: c_a + c_b would halve every hydro step for
!! nothing (docs/decisions/timestep-criteria.md).
!!
!! Self-gravity with adaptive softening (optional arguments zeta, acc_gravity_gradh): the
!! term that makes the softened gravity conserve energy when h varies (Price & Monaghan
!! 2007, eq. 27, G = 1), with zeta from density_solve,
!!   a_a = -(1/2) sum_b m_b [zeta_a/Omega_a F_ab(h_a) + zeta_b/Omega_b F_ab(h_b)] e_ab,
!! added to acc_gravity_gradh (pass the tree-gravity acceleration to accumulate it there).
!! It runs over the same pairs as the pressure term.
!! With pot_gravity as well, the tree left the near pairs as point masses (gravity.f90
!! near_newtonian) and the pair loop completes their softening: kernel.f90
!! soft_pair_correction, added to acc_gravity_gradh and pot_gravity. These are exactly the
!! pairs that are softened (r < 2 max(h_a, h_b)); coincident pairs (r = 0), which the tree
!! leaves out, add their softened potential here (no force).
!!
!! Viscosity switches (&numerics viscosity_switch; docs/decisions/viscosity-switch.md):
!!  'cullen_dehnen' (Cullen & Dehnen 2010, MNRAS 408, 669, in the form of Price et al.
!!   2018, PASA 35, e031, Sec. 2.2.9), from the time derivative of div v:
!!     A_a = xi_a max(-d(div v_a)/dt, 0),
!!     alpha_loc,a = min(10 h_a^2 A_a / c_a^2, alpha_max)   (at least alpha_min; alpha_max = 1),
!!     alpha_a = alpha_loc,a at once where alpha_loc,a > alpha_a, otherwise alpha_a decays
!!     towards alpha_loc,a on tau_a = h_a/(sigma c_a), sigma = 0.1 (exactly, over the step:
!!     alpha_a - alpha_loc,a shrinks by exp(-dt/tau_a)),
!!     xi_a = max(-div v_a, 0)^2 / (max(-div v_a, 0)^2 + |curl v_a|^2)  (1 where both vanish),
!!   the Balsara-type limiter of Phantom's shock_capturing module (squared, compression only).
!!  'morris_monaghan' (Morris & Monaghan 1997, in the form of Rosswog et al. 2000):
!!     d alpha_a/dt = -(alpha_a - alpha_min)/tau_a + max(-div v_a, 0) (alpha_max - alpha_a),
!!     tau_a = h_a/(ell c_a), ell = 0.1, alpha_max = 1.5.
!! Either way the force uses alpha_a f_a with the Balsara limiter
!!   f_a = |div v|/(|div v| + |curl v| + eps c_a/h_a).
module hydro
   use kinds, only: dp, sp, flag_kind
   use kernel, only: kernel_radius, kernel_norm, kernel_f_df, newton_rinv_cap, soft_pair_correction, soft_pair_force_phi
   use tree, only: tree_t, tree_nodes_t, tree_walk, tree_nodes_near, tree_size, tree_leaf_count, tree_leaf_info
   use eos, only: eos_sound_speed
   use density, only: grow_neighbour_buffer
   implicit none
   private

   real(dp), parameter, public :: alpha_min_default = 0.1_dp
   real(dp), parameter, public :: alpha_max_default = 1.5_dp
   !> ell (Morris & Monaghan) or sigma (Cullen & Dehnen) in tau = h/(ell c): the decay of
   !! alpha takes 1/ell sound crossings of h
   real(dp), parameter, public :: alpha_decay_default = 0.1_dp
   !> the 10 in alpha_loc = 10 h^2 A / c^2 (Price et al. 2018, Sec. 2.2.9)
   real(dp), parameter :: cullen_dehnen_source = 10.0_dp

   !> &numerics viscosity_switch: the names, in the order of the ids below
   integer, parameter, public :: viscosity_cullen_dehnen = 1, viscosity_morris_monaghan = 2
   character(len=*), parameter, public :: viscosity_switch_names(2) = &
                                          [character(len=15) :: 'cullen_dehnen', 'morris_monaghan']
   !> alpha_max of each switch (by id): Phantom's 1 for Cullen & Dehnen (1.5 broadens the
   !! Sedov shock: docs/decisions/viscosity-switch.md), 1.5 for Morris & Monaghan
   real(dp), parameter, public :: viscosity_alpha_max(2) = [1.0_dp, alpha_max_default]
   !> the 3 in v_sig = c_a + c_b - 3 w (Monaghan 1997, Springel 2005)
   real(dp), parameter :: vsig_beta = 3.0_dp
   !> the 2 in the timestep's signal speed max(c_a, c_b) - 2 w (Phantom's beta^AV)
   real(dp), parameter :: vsig_dt_beta = 2.0_dp
   !> eps in the Balsara factor's denominator, eps c/h, against 0/0
   real(dp), parameter :: balsara_eps = 1.0e-4_dp

   integer, parameter, public :: hydro_err_input = 1
   !> first size of a thread's neighbour buffer (grown on demand)
   integer, parameter :: initial_capacity = 512

   public :: hydro_forces, viscosity_switch_rate, balsara_factor
   public :: cullen_dehnen_alpha, cullen_dehnen_limiter, viscosity_switch_from_name

contains

   !> SPH accelerations, du/dt and signal velocity of the active particles. The tree's
   !! nodes must describe the current positions, masses and smoothing lengths
   !! (density_solve leaves them so). All inputs (n) or (3,n), in tree order: pos, mass,
   !! h, vel, rho (the density of the SPH sums), u (specific internal energy), omega
   !! (grad-h factor), alpha (viscosity parameter), balsara (limiter factor in [0,1]; 1
   !! disables it; or absent, with divv and curlv, to form it here: balsara_factor).
   !! gamma: EOS index. lorentz: Gamma (pressure from u/Gamma, sound speed from u).
   !! acc_visc, pot_gravity (needs zeta and acc_gravity_gradh or summed): see the module
   !! header. summed (the engine's scenes that are not relativistic): acc_sph holds the
   !! self-gravity of the active particles on entry, and the SPH acceleration (with zeta:
   !! and the softening-gradient and softening terms) is added to it, in the order
   !! (gravity + softening terms) + SPH, as acc_sph + acc_gravity_gradh would sum them.
   subroutine hydro_forces(t, n, pos, mass, h, vel, rho, u, omega, alpha, balsara, active, gamma, &
                           acc_sph, dudt, vsig, ierr, acc_visc, zeta, acc_gravity_gradh, lorentz, pot_gravity, &
                           divv, curlv, summed)
      type(tree_t), intent(in) :: t
      integer, intent(in) :: n
      real(dp), intent(in) :: pos(3, n), mass(n), h(n)
      real(dp), intent(in) :: vel(3, n), rho(n), u(n), gamma
      real(sp), intent(in) :: omega(n), alpha(n)
      real(dp), intent(in), optional :: balsara(n)
      logical(flag_kind), intent(in) :: active(n)
      real(dp), intent(inout) :: acc_sph(3, n), dudt(n)
      real(sp), intent(inout) :: vsig(n)
      integer, intent(out) :: ierr
      real(dp), intent(inout), optional :: acc_visc(3, n)
      real(sp), intent(in), optional :: zeta(n)
      real(dp), intent(inout), optional :: acc_gravity_gradh(3, n)
      real(dp), intent(in), optional :: lorentz(n)
      real(dp), intent(inout), optional :: pot_gravity(n)
      real(sp), intent(in), optional :: divv(n), curlv(n)
      logical, intent(in), optional :: summed
      real(sp), allocatable :: aux(:, :)
      type(tree_nodes_t) :: leaves
      integer, allocatable :: sub(:), nbk(:)
      real(dp), allocatable :: nbr2(:)
      real(dp) :: factor(4)
      integer :: k, il
      logical :: with_zeta, with_lorentz, split, sum_into
      ierr = 0
      sum_into = .false.
      if (present(summed)) sum_into = summed
      split = present(acc_visc)
      with_zeta = present(zeta) .and. (present(acc_gravity_gradh) .or. sum_into)
      if (n /= tree_size(t) .or. .not. (gamma > 1.0_dp) .or. (present(pot_gravity) .and. .not. with_zeta) .or. &
          .not. (present(balsara) .or. (present(divv) .and. present(curlv))) .or. &
          (sum_into .and. (split .or. present(acc_gravity_gradh)))) then
         ierr = hydro_err_input
         return
      end if
      ! per-particle factors of the pair terms: A = P/(Omega rho^2), c, alpha f,
      ! zeta/(2 Omega), computed in double precision and held in single (kinds.f90 sp):
      ! each pair term takes the same rounded factor on both sides, so momentum and
      ! energy stay conserved to round-off
      with_lorentz = present(lorentz)
      allocate (aux(4, n))
      !$omp parallel do schedule(static) private(factor)
      do k = 1, n
         if (with_lorentz) then
            factor(1) = (gamma - 1.0_dp)*(u(k)/lorentz(k))/(real(omega(k), dp)*rho(k))
         else
            factor(1) = (gamma - 1.0_dp)*u(k)/(real(omega(k), dp)*rho(k))
         end if
         factor(2) = eos_sound_speed(gamma, u(k))
         if (present(balsara)) then
            factor(3) = real(alpha(k), dp)*balsara(k)
         else
            factor(3) = real(alpha(k), dp)*balsara_value(h(k), u(k), real(divv(k), dp), real(curlv(k), dp), gamma)
         end if
         factor(4) = 0.0_dp
         if (with_zeta) factor(4) = 0.5_dp*real(zeta(k), dp)/real(omega(k), dp)
         aux(:, k) = real(factor, sp)
      end do
      !$omp end parallel do
      !$omp parallel private(leaves, sub, nbk, nbr2)
      allocate (nbk(initial_capacity), nbr2(initial_capacity))
      !$omp do schedule(dynamic, 4)
      do il = 1, tree_leaf_count(t)
         ! arrays not asked for are stood in for by acc_sph: hydro_leaf does not touch them
         if (sum_into) then
            call hydro_leaf(t, il, n, pos, mass, h, vel, rho, active, aux, acc_sph, acc_sph, &
                            split, acc_sph, with_zeta, dudt, vsig, leaves, sub, nbk, nbr2, pot_gravity, summed=.true.)
         else if (with_zeta .and. split) then
            call hydro_leaf(t, il, n, pos, mass, h, vel, rho, active, aux, acc_sph, acc_visc, &
                            split, acc_gravity_gradh, with_zeta, dudt, vsig, leaves, sub, nbk, nbr2, pot_gravity)
         else if (with_zeta) then
            call hydro_leaf(t, il, n, pos, mass, h, vel, rho, active, aux, acc_sph, acc_sph, &
                            split, acc_gravity_gradh, with_zeta, dudt, vsig, leaves, sub, nbk, nbr2, pot_gravity)
         else if (split) then
            call hydro_leaf(t, il, n, pos, mass, h, vel, rho, active, aux, acc_sph, acc_visc, &
                            split, acc_sph, with_zeta, dudt, vsig, leaves, sub, nbk, nbr2, pot_gravity)
         else
            call hydro_leaf(t, il, n, pos, mass, h, vel, rho, active, aux, acc_sph, acc_sph, &
                            split, acc_sph, with_zeta, dudt, vsig, leaves, sub, nbk, nbr2, pot_gravity)
         end if
      end do
      !$omp end do
      deallocate (nbk, nbr2)
      !$omp end parallel
   end subroutine hydro_forces

   !> acc_visc gets the viscous part only when split (else it is added to acc_sph), acc_gz
   !! the gravity softening-gradient term only when with_zeta (otherwise the caller passes
   !! any (3,n) array; it is not touched); pot_g: the softening of the tree's near pairs is
   !! completed (module header; only with with_zeta). summed: every term is added to
   !! acc_sph (hydro_forces; acc_visc and acc_gz are not touched)
   subroutine hydro_leaf(t, il, n, pos, mass, h, vel, rho, active, aux, acc_sph, acc_visc, split, acc_gz, &
                         with_zeta, dudt, vsig, leaves, sub, nbk, nbr2, pot_g, summed)
      type(tree_t), intent(in) :: t
      integer, intent(in) :: il, n
      real(dp), intent(in) :: pos(3, n), mass(n), h(n), vel(3, n), rho(n)
      logical(flag_kind), intent(in) :: active(n)
      real(sp), intent(in) :: aux(:, :)
      real(dp), intent(inout) :: acc_sph(3, n), acc_visc(3, n), acc_gz(3, n), dudt(n)
      logical, intent(in) :: split, with_zeta
      real(sp), intent(inout) :: vsig(n)
      type(tree_nodes_t), intent(inout) :: leaves
      integer, allocatable, intent(inout) :: sub(:)
      !> the neighbours of one particle: index, r^2 (filled here, grown on demand)
      integer, allocatable, intent(inout) :: nbk(:)
      real(dp), allocatable, intent(inout) :: nbr2(:)
      real(dp), intent(inout), optional :: pot_g(n)
      logical, intent(in), optional :: summed
      integer :: a, ns, j, js, jn, nnb, k, first, last
      real(dp) :: xa(3), ha, va(3), aa, ca, ala, rhoa, rs, d(3), r2, r, rinv, hb
      real(dp) :: f, df, fa, fb, ex(3), w, fp, vs, pi_ab, fbar, ap(3), av(3), du, vmax
      real(dp) :: hainv, hainv4, hbinv, za, ag(3), lo(3), hi(3), hmax, rcap, frs, phs, pg, cb
      logical :: any_active, with_soft

      call tree_leaf_info(t, il, first, last, lo, hi, hmax)
      any_active = any(active(first:last))
      if (.not. any_active) return
      call tree_walk(t, lo, hi, kernel_radius*hmax, .true., leaves)
      with_soft = present(pot_g)

      do a = first, last
         if (.not. active(a)) cycle
         xa = pos(:, a)
         ha = h(a)
         hainv = 1.0_dp/ha
         hainv4 = hainv**4
         va = vel(:, a)
         aa = real(aux(1, a), dp)
         ca = real(aux(2, a), dp)
         ala = real(aux(3, a), dp)
         rhoa = rho(a)
         za = real(aux(4, a), dp)
         rcap = newton_rinv_cap(ha)
         pg = 0.0_dp
         ag = 0.0_dp
         ap = 0.0_dp
         av = 0.0_dp
         du = 0.0_dp
         vmax = ca
         call tree_nodes_near(leaves, xa, kernel_radius*ha, .true., sub, ns)
         ! the pairs with r < kernel_radius max(h_a, h_b), in leaf order: each candidate is
         ! written at nnb + 1 and kept by advancing nnb, branch-free (the test is unpredictable)
         nnb = 0
         do js = 1, ns
            j = sub(js)
            if (nnb + leaves%last(j) - leaves%first(j) + 2 > size(nbk)) &
               call grow_neighbour_buffer(nbk, nbr2, nnb + leaves%last(j) - leaves%first(j) + 2)
            do k = leaves%first(j), leaves%last(j)
               d = xa - pos(:, k)
               r2 = d(1)*d(1) + d(2)*d(2) + d(3)*d(3)
               rs = kernel_radius*max(ha, h(k))
               nbk(nnb + 1) = k
               nbr2(nnb + 1) = r2
               nnb = nnb + merge(1, 0, r2 < rs*rs .and. k /= a)
            end do
         end do
         do jn = 1, nnb
            k = nbk(jn)
            r2 = nbr2(jn)
            d = xa - pos(:, k)
            hb = h(k)
            if (r2 <= 0.0_dp) then
               ! coincident: no force; the tree left the pair out, its softened potential here
               if (with_soft) then
                  call soft_pair_force_phi(0.0_dp, hainv, 1.0_dp/hb, 0.0_dp, frs, phs)
                  pg = pg + mass(k)*phs
               end if
               cycle
            end if
            r = sqrt(r2)
            rinv = 1.0_dp/r
            call kernel_f_df(r*hainv, f, df)
            fa = kernel_norm*df*hainv4
            hbinv = 1.0_dp/hb
            call kernel_f_df(r*hbinv, f, df)
            fb = kernel_norm*df*(hbinv*hbinv)**2
            ex = d*rinv
            w = (va(1) - vel(1, k))*ex(1) + (va(2) - vel(2, k))*ex(2) + (va(3) - vel(3, k))*ex(3)
            fp = mass(k)*(aa*fa + real(aux(1, k), dp)*fb)
            ap = ap - fp*ex
            ag = ag - mass(k)*(za*fa + real(aux(4, k), dp)*fb)*ex
            if (with_soft) then
               call soft_pair_correction(r, hainv, hbinv, rinv, rcap, frs, phs)
               ag = ag - mass(k)*frs*d
               pg = pg + mass(k)*phs
            end if
            du = du + aa*mass(k)*w*fa
            cb = real(aux(2, k), dp)
            vs = ca + cb - vsig_beta*min(w, 0.0_dp)
            vmax = max(vmax, max(ca, cb) - vsig_dt_beta*min(w, 0.0_dp))
            if (w < 0.0_dp) then
               pi_ab = -0.25_dp*(ala + real(aux(3, k), dp))*vs*w/(0.5_dp*(rhoa + rho(k)))
               fbar = 0.5_dp*(fa + fb)
               av = av - mass(k)*pi_ab*fbar*ex
               du = du + 0.5_dp*mass(k)*pi_ab*w*fbar
            end if
         end do
         if (present(summed)) then
            if (with_zeta) then
               acc_sph(:, a) = (acc_sph(:, a) + ag) + (ap + av)
            else
               acc_sph(:, a) = acc_sph(:, a) + (ap + av)
            end if
         else if (split) then
            acc_sph(:, a) = ap
            acc_visc(:, a) = av
         else
            acc_sph(:, a) = ap + av
         end if
         if (with_zeta .and. .not. present(summed)) acc_gz(:, a) = acc_gz(:, a) + ag
         if (with_soft) pot_g(a) = pot_g(a) + pg
         dudt(a) = du
         vsig(a) = real(vmax, sp)
      end do
   end subroutine hydro_leaf

   !> d alpha/dt of the Morris & Monaghan (1997) switch for the active particles
   !! (alpha_min, alpha_max, ell: see the module header; defaults *_default)
   subroutine viscosity_switch_rate(n, h, u, divv, alpha, gamma, alpha_min, alpha_max, ell, &
                                    active, dalphadt)
      integer, intent(in) :: n
      real(dp), intent(in) :: h(n), u(n), divv(n), alpha(n), gamma, alpha_min, alpha_max, ell
      logical, intent(in) :: active(n)
      real(dp), intent(inout) :: dalphadt(n)
      integer :: i
      real(dp) :: c
      !$omp parallel do schedule(static) private(c)
      do i = 1, n
         if (.not. active(i)) cycle
         c = eos_sound_speed(gamma, u(i))
         dalphadt(i) = -(alpha(i) - alpha_min)*ell*c/h(i) &
                       + max(-divv(i), 0.0_dp)*(alpha_max - alpha(i))
      end do
      !$omp end parallel do
   end subroutine viscosity_switch_rate

   !> alpha after a step of length dt of the Cullen & Dehnen switch (module header), from
   !! alpha_old, h, u, div v, |curl v| and d(div v)/dt at the step's end
   pure elemental function cullen_dehnen_alpha(alpha_old, dt, h, u, divv, curlv, ddivv_dt, gamma, &
                                                alpha_min, alpha_max, sigma) result(alpha)
      real(dp), intent(in) :: alpha_old, dt, h, u, divv, curlv, ddivv_dt, gamma, alpha_min, alpha_max, sigma
      real(dp) :: alpha
      real(dp) :: c, c2, source, alpha_loc
      c = eos_sound_speed(gamma, u)
      c2 = c*c
      source = cullen_dehnen_source*h*h*cullen_dehnen_limiter(divv, curlv)*max(-ddivv_dt, 0.0_dp)
      ! min(source/c^2, alpha_max) without dividing by a vanishing c^2
      if (source > 0.0_dp .and. source >= alpha_max*c2) then
         alpha_loc = alpha_max
      else if (source > 0.0_dp) then
         alpha_loc = source/c2
      else
         alpha_loc = 0.0_dp
      end if
      alpha_loc = max(alpha_loc, alpha_min)
      if (alpha_loc >= alpha_old) then
         alpha = alpha_loc
      else
         alpha = alpha_loc + (alpha_old - alpha_loc)*exp(-sigma*c*dt/h)
      end if
      alpha = min(max(alpha, alpha_min), alpha_max)
   end function cullen_dehnen_alpha

   !> xi = max(-div v, 0)^2 / (max(-div v, 0)^2 + |curl v|^2), 1 where both vanish
   pure elemental function cullen_dehnen_limiter(divv, curlv) result(xi)
      real(dp), intent(in) :: divv, curlv
      real(dp) :: xi
      real(dp) :: compression, den
      compression = max(-divv, 0.0_dp)**2
      den = compression + curlv*curlv
      if (den > 0.0_dp) then
         xi = compression/den
      else
         xi = 1.0_dp
      end if
   end function cullen_dehnen_limiter

   !> the id of a viscosity_switch_names entry; 0 when the name is not one of them
   pure function viscosity_switch_from_name(name) result(id)
      character(len=*), intent(in) :: name
      integer :: id
      ! character comparison pads with blanks: trailing spaces do not matter; 0 if absent
      id = findloc(viscosity_switch_names, name, dim=1)
   end function viscosity_switch_from_name

   !> Balsara (1995) limiter f = |div v|/(|div v| + |curl v| + eps c/h) (all particles)
   subroutine balsara_factor(n, h, u, divv, curlv, gamma, f)
      integer, intent(in) :: n
      real(dp), intent(in) :: h(n), u(n), divv(n), curlv(n), gamma
      real(dp), intent(out) :: f(n)
      integer :: i
      !$omp parallel do schedule(static)
      do i = 1, n
         f(i) = balsara_value(h(i), u(i), divv(i), curlv(i), gamma)
      end do
      !$omp end parallel do
   end subroutine balsara_factor

   !> the Balsara factor of one particle (module header)
   pure real(dp) function balsara_value(h, u, divv, curlv, gamma) result(f)
      real(dp), intent(in) :: h, u, divv, curlv, gamma
      real(dp) :: den
      den = abs(divv) + abs(curlv) + balsara_eps*eos_sound_speed(gamma, u)/h
      if (den > 0.0_dp) then
         f = abs(divv)/den
      else
         f = 0.0_dp
      end if
   end function balsara_value

end module hydro
