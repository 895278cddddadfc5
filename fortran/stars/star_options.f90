!> star_options: the star of a disruption (&star) and its relaxation (&relax).
module star_options
   use kinds, only: dp
   use options, only: option_registry_t, value_len
   implicit none
   private

   type, public :: star_options_t
      real(dp) :: mass_msun = 1.0_dp
      real(dp) :: radius_rsun = 1.0_dp
      real(dp) :: gamma = 5.0_dp/3.0_dp
      integer :: n_particles = 20000
      character(len=value_len) :: ic_file = ''
   end type star_options_t

   !> the relaxation methods of scene relax (docs/decisions/star-relaxation-shift.md)
   character(len=*), parameter, public :: relax_method_names(2) = [character(len=8) :: 'shift', 'damped']

   type, public :: relax_options_t
      character(len=value_len) :: method = 'shift'
      real(dp) :: damping = 2.0_dp
      real(dp) :: ekin_stop = 1.0e-4_dp
      real(dp) :: shift_stop = 1.0e-2_dp
      real(dp) :: shift_damping = 4.0_dp
   end type relax_options_t

   public :: star_options_register, relax_options_register

contains

   subroutine star_options_register(reg, o)
      type(option_registry_t), intent(inout) :: reg
      type(star_options_t), target, intent(inout) :: o
      call reg%add_real('star', 'mass_msun', o%mass_msun, '1.0', 'stellar mass', unit='Msun', gt='0')
      call reg%add_real('star', 'radius_rsun', o%radius_rsun, '1.0', 'stellar radius', unit='Rsun', gt='0')
      call reg%add_real('star', 'gamma', o%gamma, '1.6666666666666667', &
                        'adiabatic index of the gamma-law EOS (polytrope n = 1/(gamma - 1))', gt='1', le='3')
      call reg%add_int('star', 'n_particles', o%n_particles, '20000', &
                       'SPH particles of the star (scenes `tde`, `relax`); a kernel holds about 58 neighbours, '// &
                       'so fewer than 100 particles make no star', ge='100')
      call reg%add_string('star', 'ic_file', o%ic_file, '', &
                          'a relaxed-star snapshot to use instead of the cache (scene `tde`; '// &
                          './tdek fills it from the cache when empty)')
   end subroutine star_options_register

   subroutine relax_options_register(reg, o)
      type(option_registry_t), intent(inout) :: reg
      type(relax_options_t), target, intent(inout) :: o
      call reg%add_string('relax', 'method', o%method, 'shift', &
                          '`shift`: global iterations of damped kicks and drifts on each particle''s own '// &
                          'step, no viscosity, entropy fixed, until `shift_stop` (a 10^5-particle star in '// &
                          'minutes); `damped`: the star evolved on block steps with viscosity and the '// &
                          'damping until `ekin_stop` (docs/decisions/star-relaxation-shift.md)', &
                          choices=relax_method_names)
      call reg%add_real('relax', 'damping', o%damping, '2.0', &
                        'method `damped`: damping rate k per dynamical time t_dyn = (R*^3/GM*)^(1/2): '// &
                        'a -= (k/t_dyn) v (0 = none); '// &
                        'with 2 a 10^4-particle star reaches the `ekin_stop` in 4 t_dyn '// &
                        '(docs/decisions/star-relaxation.md)', unit='1/t_dyn', ge='0')
      call reg%add_real('relax', 'ekin_stop', o%ekin_stop, '1.0e-4', &
                        'method `damped`: stop relaxing when E_kin/|E_grav| stays below this', &
                        unit='E_kin/|E_grav|', ge='0')
      call reg%add_real('relax', 'shift_stop', o%shift_stop, '1.0e-2', &
                        'method `shift`: after one t_dyn of its clock, stop when the mass-weighted rms '// &
                        'displacement of one iteration, in units of h, is below this (0: run to `run.t_end`)', &
                        unit='h', ge='0')
      call reg%add_real('relax', 'shift_damping', o%shift_damping, '4.0', &
                        'method `shift`: damping k per t_dyn of the iterations'' velocity memory, '// &
                        'v <- max(0, 1 - k tau) v + a tau; 4 is near critical for the fundamental mode; '// &
                        'a large k gives the plain shift 1/2 a dt^2 from rest', unit='1/t_dyn', ge='0')
   end subroutine relax_options_register

end module star_options
